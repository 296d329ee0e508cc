//! Robustness of the OctoMap-compatible octree (`generative::map`): corrupt, truncated and
//! malformed input is refused with an error naming the problem (never a panic), bad clouds
//! leave the tree untouched, files are written atomically, and the tree keeps its invariants
//! (summaries, pruning, clamping, node count, change detection) under random scans.
//! Conformance with OctoMap itself is `tests/octomap_conformance.rs`.

use actinf::Error;
use actinf::generative::map::{
    DepthKind, Intrinsics, KeyCoder, LABEL_SLOTS, LabelPalette, OcTreeKey, OccupancyOctree,
    OccupancyParams, PointCloud, RigidTransform, ScanFile, ScanUpdate, SemanticOctree,
    back_project, compute_update,
};
use proptest::prelude::*;
use proptest::sample::Index;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const SOURCE: &str = "robustness-input";

fn fixture(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/octomap/edge")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn params() -> OccupancyParams {
    OccupancyParams::default()
}

/// Length of the text header, up to and including its `data` line.
fn header_len(bytes: &[u8]) -> usize {
    let pat = b"\ndata\n";
    bytes
        .windows(pat.len())
        .position(|w| w == pat)
        .expect("a header with a data line")
        + pat.len()
}

/// The `size` a header announces.
fn header_size(bytes: &[u8]) -> usize {
    let h = std::str::from_utf8(&bytes[..header_len(bytes)]).unwrap();
    h.lines()
        .find_map(|l| l.strip_prefix("size "))
        .expect("a size line")
        .trim()
        .parse()
        .unwrap()
}

/// The bytes with each header line replaced by `edit(line)` (`None` drops it); the data after
/// the header is kept.
fn edit_header(bytes: &[u8], edit: impl Fn(&str) -> Option<String>) -> Vec<u8> {
    let h = header_len(bytes);
    let text = std::str::from_utf8(&bytes[..h]).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if let Some(l) = edit(line) {
            out.push_str(&l);
            out.push('\n');
        }
    }
    let mut v = out.into_bytes();
    v.extend_from_slice(&bytes[h..]);
    v
}

/// Replaces the header line starting with `key ` (or equal to `key`) by `with`.
fn set_line(bytes: &[u8], key: &str, with: Option<&str>) -> Vec<u8> {
    edit_header(bytes, |l| {
        if l == key || l.starts_with(&format!("{key} ")) {
            with.map(str::to_string)
        } else {
            Some(l.to_string())
        }
    })
}

/// The message of a parse error (checking it names our source), or a panic for anything else.
fn parse_message<T>(r: actinf::Result<T>) -> String {
    match r {
        Err(Error::Parse {
            source_name,
            message,
        }) => {
            assert_eq!(source_name, SOURCE);
            message
        }
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("expected a parse error, got a tree"),
    }
}

/// The file readers under test.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    Bt,
    Ot,
    /// A `ColorOcTree` `.ot` read as a semantic octree.
    ColorOt,
    /// A `ColorOcTree` `.ot` read as an occupancy octree (colours dropped).
    ColorOtAsOcTree,
}

const FORMATS: [Format; 4] = [
    Format::Bt,
    Format::Ot,
    Format::ColorOt,
    Format::ColorOtAsOcTree,
];

/// What a successful read gave.
struct Decoded {
    size: usize,
    dump: String,
    /// The tree written back in the same format, where that must reproduce the input.
    rewritten: Option<Vec<u8>>,
}

impl Format {
    fn file(self) -> &'static str {
        match self {
            Format::Bt => "reference.bt",
            Format::Ot => "reference.ot",
            Format::ColorOt | Format::ColorOtAsOcTree => "reference_color.ot",
        }
    }

    fn read(self, bytes: &[u8]) -> actinf::Result<Decoded> {
        let p = params();
        Ok(match self {
            Format::Bt => {
                let t = OccupancyOctree::from_bt_bytes(bytes, p, SOURCE)?;
                Decoded {
                    size: t.size(),
                    dump: t.leaf_dump(),
                    rewritten: None,
                }
            }
            Format::Ot => {
                let t = OccupancyOctree::from_ot_bytes(bytes, p, SOURCE)?;
                Decoded {
                    size: t.size(),
                    dump: t.leaf_dump(),
                    rewritten: Some(t.to_ot_bytes()),
                }
            }
            Format::ColorOt => {
                let t =
                    SemanticOctree::from_color_ot_bytes(bytes, p, &LabelPalette::hashed(), SOURCE)?;
                Decoded {
                    size: t.size(),
                    dump: t.leaf_dump_with(|d| format!(" {:?}", d.votes)),
                    rewritten: None,
                }
            }
            Format::ColorOtAsOcTree => {
                let t = OccupancyOctree::from_ot_bytes(bytes, p, SOURCE)?;
                Decoded {
                    size: t.size(),
                    dump: t.leaf_dump(),
                    rewritten: None,
                }
            }
        })
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Corrupt, truncated and malformed files.

#[test]
fn truncated_files_are_parse_errors_naming_the_cut() {
    for f in FORMATS {
        let bytes = fixture(f.file());
        // The whole file reads (so the failures below are the cuts' doing).
        let whole = f.read(&bytes).unwrap_or_else(|e| panic!("{f:?}: {e}"));
        assert_eq!(whole.size, header_size(&bytes), "{f:?}");
        let h = header_len(&bytes);
        let first_line = bytes.iter().position(|&b| b == b'\n').unwrap();
        let mut cuts: Vec<usize> = (0..bytes.len()).step_by(97).collect();
        cuts.extend([first_line, h - 2, h - 1, h, h + 1, bytes.len() - 1]);
        for cut in cuts {
            let m = parse_message(f.read(&bytes[..cut]));
            let expected = if cut < first_line {
                "first line"
            } else if cut < h - 1 {
                "header ends before its `data` line"
            } else {
                // `data` without its newline still ends the header.
                "truncated tree data"
            };
            assert!(
                m.contains(expected),
                "{f:?} cut at {cut} of {}: {m:?} should say {expected:?}",
                bytes.len()
            );
        }
    }
}

#[test]
fn bytes_after_the_tree_are_parse_errors() {
    for f in FORMATS {
        let bytes = fixture(f.file());
        for extra in [&[0u8][..], &[0xff], &[1, 2, 3]] {
            let mut b = bytes.clone();
            b.extend_from_slice(extra);
            let m = parse_message(f.read(&b));
            assert!(
                m.contains(&format!("{} bytes after the tree data", extra.len())),
                "{f:?}: {m:?}"
            );
        }
    }
}

#[test]
fn malformed_headers_are_parse_errors_naming_the_field() {
    for f in FORMATS {
        let bytes = fixture(f.file());
        let size = header_size(&bytes);
        let mut cases: Vec<(String, Vec<u8>, String)> = vec![
            (
                "wrong first line".into(),
                edit_header(&bytes, |l| {
                    Some(if l.starts_with("# Octomap") {
                        "# Octomap OcTree ascii file".into()
                    } else {
                        l.into()
                    })
                }),
                "first line".into(),
            ),
            ("empty file".into(), Vec::new(), "first line".into()),
            (
                "no res".into(),
                set_line(&bytes, "res", None),
                "no `res` line".into(),
            ),
            (
                "no size".into(),
                set_line(&bytes, "size", None),
                "no `size` line".into(),
            ),
            (
                "no data line, no data".into(),
                set_line(&bytes[..header_len(&bytes)], "data", None),
                "`data` line".into(),
            ),
            (
                "size one too many".into(),
                set_line(&bytes, "size", Some(&format!("size {}", size + 1))),
                "header says".into(),
            ),
            (
                "size one too few".into(),
                set_line(&bytes, "size", Some(&format!("size {}", size - 1))),
                "header says".into(),
            ),
        ];
        for res in [
            "res 0", "res -0.1", "res nan", "res NaN", "res inf", "res", "res x",
        ] {
            cases.push((
                res.into(),
                set_line(&bytes, "res", Some(res)),
                "resolution".into(),
            ));
        }
        for s in ["size -3", "size x", "size", "size 1.5"] {
            cases.push((s.into(), set_line(&bytes, "size", Some(s)), "`size`".into()));
        }
        let wrong_id = match f {
            Format::Bt => "ColorOcTree",
            Format::Ot | Format::ColorOtAsOcTree => "FooTree",
            Format::ColorOt => "OcTree",
        };
        cases.push((
            format!("id {wrong_id}"),
            set_line(&bytes, "id", Some(&format!("id {wrong_id}"))),
            format!("tree type \"{wrong_id}\""),
        ));
        if f != Format::Bt {
            // Only pre-1.4 `.bt` files may omit the tree type.
            cases.push((
                "no id".into(),
                set_line(&bytes, "id", None),
                "tree type \"\"".into(),
            ));
        }
        for (what, b, expected) in &cases {
            let m = parse_message(f.read(b));
            assert!(
                m.contains(expected),
                "{f:?}, {what}: {m:?} should say {expected:?}"
            );
        }
        // The data line removed with the data kept is still refused (however it reads).
        parse_message(f.read(&set_line(&bytes, "data", None)));
        // Controls: the edits themselves do not break a file.
        let commented = edit_header(&bytes, |l| {
            Some(if l.starts_with("res") {
                format!("# a comment\n{l}")
            } else {
                l.into()
            })
        });
        assert_eq!(f.read(&commented).unwrap().size, size, "{f:?}");
        assert_eq!(
            f.read(&set_line(&bytes, "size", Some(&format!("size {size}"))))
                .unwrap()
                .size,
            size
        );
    }
    // A file of the other kind is refused by its first line.
    let (bt, ot) = (fixture("reference.bt"), fixture("reference.ot"));
    assert!(parse_message(Format::Ot.read(&bt)).contains("first line"));
    assert!(parse_message(Format::Bt.read(&ot)).contains("first line"));
    // A pre-1.4 `.bt` without `id` reads as an OcTree.
    assert_eq!(
        Format::Bt.read(&set_line(&bt, "id", None)).unwrap().dump,
        Format::Bt.read(&bt).unwrap().dump
    );
}

/// An `.ot` chain of `levels + 1` nodes, each the only child of the one before; the last
/// node's child mask is `last_mask`.
fn ot_chain(levels: usize, last_mask: u8) -> Vec<u8> {
    let header = set_line(
        &fixture("reference.ot")[..header_len(&fixture("reference.ot"))],
        "size",
        Some(&format!("size {}", levels + 1)),
    );
    let mut b = header;
    for d in 0..=levels {
        b.extend_from_slice(&1.5f32.to_le_bytes());
        b.push(if d < levels { 0x01 } else { last_mask });
    }
    b
}

/// A `.bt` chain: `inner` words marking child 0 as an inner node, then one marking it an
/// occupied leaf.
fn bt_chain(inner: usize) -> Vec<u8> {
    let bt = fixture("reference.bt");
    let mut b = set_line(
        &bt[..header_len(&bt)],
        "size",
        Some(&format!("size {}", inner + 2)),
    );
    for _ in 0..inner {
        b.extend_from_slice(&0b11u16.to_le_bytes());
    }
    b.extend_from_slice(&0b10u16.to_le_bytes());
    b
}

#[test]
fn trees_deeper_than_sixteen_levels_are_refused() {
    // Sixteen levels below the root are fine: one finest voxel.
    let ot = OccupancyOctree::from_ot_bytes(&ot_chain(16, 0), params(), SOURCE).unwrap();
    assert_eq!(ot.size(), 17);
    assert_eq!(ot.leaves().len(), 1);
    assert_eq!(ot.leaves()[0].depth, 16);
    let bt = OccupancyOctree::from_bt_bytes(&bt_chain(15), params(), SOURCE).unwrap();
    assert_eq!(bt.size(), 17);
    assert_eq!(bt.leaves()[0].depth, 16);
    assert_eq!(bt.data(bt.leaves()[0].id).0, params().clamp_max);
    // A finest voxel with children is not.
    for b in [ot_chain(16, 0x01), ot_chain(16, 0x80)] {
        let m = parse_message(OccupancyOctree::from_ot_bytes(&b, params(), SOURCE));
        assert!(m.contains("finest-level voxel"), "{m:?}");
    }
    let m = parse_message(OccupancyOctree::from_bt_bytes(
        &bt_chain(16),
        params(),
        SOURCE,
    ));
    assert!(m.contains("finest-level voxel"), "{m:?}");
    // A non-finite value in an `.ot` node.
    let mut nan = ot_chain(3, 0);
    let at = nan.len() - 5;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(
        parse_message(OccupancyOctree::from_ot_bytes(&nan, params(), SOURCE))
            .contains("not finite")
    );
}

/// A read of arbitrary bytes: an error must be a parse error; a tree must have the size the
/// header announced, dump its leaves, and (`.ot`) write back the bytes it was read from.
fn check_read(f: Format, bytes: &[u8], announced: usize) -> Result<(), TestCaseError> {
    match f.read(bytes) {
        Ok(d) => {
            prop_assert_eq!(d.size, announced);
            prop_assert!(d.dump.starts_with("# leaves "));
            if let Some(w) = d.rewritten {
                prop_assert!(w == bytes, "{:?}: an accepted file does not write back", f);
            }
        }
        Err(Error::Parse { source_name, .. }) => prop_assert_eq!(source_name, SOURCE),
        Err(e) => prop_assert!(false, "{:?}: not a parse error: {}", f, e),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn flipped_bytes_never_panic(
        fi in 0usize..FORMATS.len(),
        flips in prop::collection::vec((any::<Index>(), 1u8..=255), 1..6),
    ) {
        let f = FORMATS[fi];
        let mut bytes = fixture(f.file());
        let (h, announced) = (header_len(&bytes), header_size(&bytes));
        for (i, x) in flips {
            let at = h + i.index(bytes.len() - h);
            bytes[at] ^= x;
        }
        check_read(f, &bytes, announced)?;
    }

    #[test]
    fn random_data_after_a_header_never_panics(
        fi in 0usize..FORMATS.len(),
        size in 0usize..48,
        data in prop::collection::vec(any::<u8>(), 0..400),
    ) {
        let f = FORMATS[fi];
        let fx = fixture(f.file());
        let mut bytes = set_line(&fx[..header_len(&fx)], "size", Some(&format!("size {size}")));
        bytes.extend_from_slice(&data);
        check_read(f, &bytes, size)?;
    }
}

// ---------------------------------------------------------------------------------------------
// Random scans, shared by the tree properties below.

#[derive(Clone, Debug)]
struct Scan {
    origin: [f32; 3],
    points: Vec<[f32; 3]>,
}

/// A sequence of scans at one resolution and range: two or three random views (random
/// origins near a base voxel, random points within 3 m) each seen three times, every one also
/// hitting the eight voxels of an aligned 2×2×2 `block` (which is then pruned into its parent,
/// expanded by the next scan, and finally clamped), and a last scan whose ray along +x from the
/// base voxel's centre crosses the clamped, pruned block (expanding it).
#[derive(Clone, Debug)]
struct Session {
    resolution: f64,
    max_range: f64,
    scans: Vec<Scan>,
    block: [OcTreeKey; 8],
    /// The block voxels on the last scan's axis ray.
    crossed: Vec<OcTreeKey>,
}

fn session() -> impl Strategy<Value = Session> {
    let cloud = |n| prop::collection::vec(prop::array::uniform3(-3.0f32..3.0), 0..=n);
    (
        prop::sample::select(vec![0.05, 0.1, 0.2]),
        prop::sample::select(vec![-1.0, 2.5]),
        prop::array::uniform3(-1.0f32..1.0),
        prop::collection::vec((prop::array::uniform3(-0.3f32..0.3), cloud(100)), 2..=3),
        cloud(40),
    )
        .prop_map(|(resolution, max_range, base, views, extra)| {
            let coder = KeyCoder::new(resolution).unwrap();
            let k0 = coder.point_to_key(base).unwrap();
            let centre = |k: OcTreeKey| coder.key_to_point(k).map(|v| v as f32);
            let origin = centre(k0);
            let b = [(k0.0[0] + 8) & !1, k0.0[1] & !1, k0.0[2] & !1];
            let block: [OcTreeKey; 8] = std::array::from_fn(|i| {
                OcTreeKey([
                    b[0] + (i & 1) as u16,
                    b[1] + (i >> 1 & 1) as u16,
                    b[2] + (i >> 2 & 1) as u16,
                ])
            });
            let shift = |p: [f32; 3]| [0, 1, 2].map(|a| p[a] + origin[a]);
            let mut scans = Vec::new();
            for _ in 0..3 {
                for (jitter, pts) in &views {
                    scans.push(Scan {
                        origin: shift(*jitter),
                        points: pts
                            .iter()
                            .map(|p| shift(*p))
                            .chain(block.iter().map(|k| centre(*k)))
                            .collect(),
                    });
                }
            }
            let far = [origin[0] + 20.0 * resolution as f32, origin[1], origin[2]];
            let others = extra
                .iter()
                .map(|p| shift(*p))
                .filter(|p| coder.point_to_key(*p).is_none_or(|k| !block.contains(&k)));
            scans.push(Scan {
                origin,
                points: std::iter::once(far).chain(others).collect(),
            });
            let crossed = block
                .iter()
                .filter(|k| k.0[1] == k0.0[1] && k.0[2] == k0.0[2])
                .copied()
                .collect();
            Session {
                resolution,
                max_range,
                scans,
                block,
                crossed,
            }
        })
}

fn build(s: &Session) -> OccupancyOctree {
    let mut t = OccupancyOctree::with_resolution(s.resolution).unwrap();
    for c in &s.scans {
        t.insert_point_cloud(&c.points, c.origin, s.max_range)
            .unwrap();
    }
    t
}

/// OctoMap's key-by-key `insertPointCloud`: a miss in every free voxel, then a hit in every
/// occupied one, each through the single-voxel update.
fn insert_key_by_key(t: &mut OccupancyOctree, c: &Scan, max_range: f64) -> ScanUpdate {
    let u = compute_update(t.coder(), &c.points, c.origin, max_range).unwrap();
    for k in &u.free {
        t.update_occupied(*k, false);
    }
    for k in &u.occupied {
        t.update_occupied(*k, true);
    }
    u
}

/// Walks the tree from the root: every inner node holds the maximum log-odds of its existing
/// children, none has eight equal leaf children (all prunable nodes are pruned), no node below
/// the finest depth has children, every leaf is within the clamps, and `size()` counts exactly
/// the nodes reachable from the root.
fn check_invariants(t: &OccupancyOctree) -> Result<(), TestCaseError> {
    let p = *t.params();
    let Some(root) = t.root() else {
        prop_assert_eq!(t.size(), 0);
        return Ok(());
    };
    let mut stack = vec![(root, 0u32)];
    let mut count = 0usize;
    while let Some((id, depth)) = stack.pop() {
        count += 1;
        let kids: Vec<_> = (0..8).filter_map(|i| t.child(id, i)).collect();
        prop_assert_eq!(t.has_children(id), !kids.is_empty());
        if kids.is_empty() {
            let l = t.data(id).0;
            prop_assert!(
                (p.clamp_min..=p.clamp_max).contains(&l),
                "leaf at depth {} has log-odds {} outside the clamps",
                depth,
                l
            );
            continue;
        }
        prop_assert!(depth < 16, "a node at depth {} has children", depth);
        let max = kids
            .iter()
            .map(|&c| t.data(c).0)
            .fold(f32::NEG_INFINITY, f32::max);
        prop_assert_eq!(t.data(id).0, max, "inner node at depth {}", depth);
        let first = *t.data(kids[0]);
        let prunable = kids.len() == 8
            && kids
                .iter()
                .all(|&c| !t.has_children(c) && *t.data(c) == first);
        prop_assert!(!prunable, "unpruned node at depth {}", depth);
        stack.extend(kids.iter().map(|&c| (c, depth + 1)));
    }
    prop_assert_eq!(count, t.size());
    Ok(())
}

/// Whether the voxel at `key` is occupied, `None` when unknown (a voxel inside a pruned leaf
/// is known: it has the leaf's value).
fn state(t: &OccupancyOctree, key: OcTreeKey) -> Option<bool> {
    t.search(key)
        .map(|(id, _)| t.data(id).0 >= t.params().occupied)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    // 2. Round trips through both formats.
    #[test]
    fn random_trees_round_trip_through_ot_and_bt(s in session()) {
        let tree = build(&s);
        let ot = tree.to_ot_bytes();
        let back = OccupancyOctree::from_ot_bytes(&ot, *tree.params(), SOURCE).unwrap();
        prop_assert!(back.to_ot_bytes() == ot, ".ot does not write back identically");
        prop_assert!(back.leaf_dump() == tree.leaf_dump(), ".ot leaves differ");
        prop_assert_eq!(back.size(), tree.size());
        check_invariants(&back)?;

        let bt = tree.to_bt_bytes();
        let bt_back = OccupancyOctree::from_bt_bytes(&bt, *tree.params(), SOURCE).unwrap();
        let mut ml = tree.clone();
        ml.to_max_likelihood();
        prop_assert!(bt_back.leaf_dump() == ml.leaf_dump(), ".bt leaves differ from the ML tree");
        prop_assert_eq!(bt_back.size(), ml.size());
        prop_assert!(bt_back.to_bt_bytes() == bt, ".bt does not write back identically");
        prop_assert!(ml.to_bt_bytes() == bt, "the ML tree writes another .bt");
        check_invariants(&ml)?;
        check_invariants(&bt_back)?;
        let p = *tree.params();
        for l in ml.leaves() {
            let v = ml.data(l.id).0;
            prop_assert!(v == p.clamp_min || v == p.clamp_max, "ML leaf log-odds {}", v);
        }
        // Writing the tree did not touch it.
        prop_assert!(tree.to_ot_bytes() == ot);
    }

    // 3. The batched update is the key-by-key one.
    #[test]
    fn batched_update_equals_key_by_key(s in session()) {
        let mut batched = OccupancyOctree::with_resolution(s.resolution).unwrap();
        let mut keywise = batched.clone();
        batched.enable_change_detection();
        keywise.enable_change_detection();
        let last = s.scans.len() - 1;
        for (i, c) in s.scans.iter().enumerate() {
            let u = batched.insert_point_cloud(&c.points, c.origin, s.max_range).unwrap();
            let v = insert_key_by_key(&mut keywise, c, s.max_range);
            prop_assert_eq!(&u, &v);
            // Free and occupied are disjoint, each strictly increasing in Morton order.
            for keys in [&u.free, &u.occupied] {
                prop_assert!(keys.windows(2).all(|w| w[0].morton() < w[1].morton()));
            }
            let occupied: BTreeSet<_> = u.occupied.iter().collect();
            prop_assert!(u.free.iter().all(|k| !occupied.contains(k)));
            prop_assert!(
                batched.to_ot_bytes() == keywise.to_ot_bytes(),
                "trees differ after scan {}", i
            );
            prop_assert_eq!(batched.changed_keys(), keywise.changed_keys(), "scan {}", i);
            if i + 1 == last {
                // The block was seen in every scan so far: pruned (and clamped).
                let (id, depth) = batched.search(s.block[0]).unwrap();
                prop_assert!(depth < 16, "the block is not pruned");
                prop_assert_eq!(batched.data(id).0, batched.params().clamp_max);
            }
        }
        // The last ray crossed the block: expanded, its crossed voxels freed once.
        let p = *batched.params();
        for k in &s.crossed {
            let (id, depth) = batched.search(*k).unwrap();
            prop_assert_eq!(depth, 16);
            prop_assert_eq!(batched.data(id).0, p.clamp_max + p.miss);
        }
        prop_assert!(!s.crossed.is_empty());
    }

    // 4. Invariants after random insertions.
    #[test]
    fn random_insertions_keep_the_tree_invariants(s in session()) {
        let mut t = OccupancyOctree::with_resolution(s.resolution).unwrap();
        for (i, c) in s.scans.iter().enumerate() {
            t.insert_point_cloud(&c.points, c.origin, s.max_range).unwrap();
            check_invariants(&t)?;
            if i + 2 == s.scans.len() {
                // The block at least is pruned before the last scan.
                prop_assert!(t.leaves().iter().any(|l| l.depth < 16), "nothing is pruned");
            }
        }
        t.to_max_likelihood();
        check_invariants(&t)?;
    }

    // 5. Change detection.
    //
    // OctoMap's semantics (`record_change` in tree.rs, `updateNodeRecurs` in OctoMap): a finest
    // voxel whose node is created by an update is recorded as new (`true`) and stays so; an
    // existing voxel (including one inside a pruned leaf, which an update expands rather than
    // creates) is recorded (`false`) when an update flips its occupancy state, and a second
    // flip removes the record. Voxels are only ever changed by updates to them, so since the
    // last reset the record holds exactly the updated voxels that were unknown at the reset
    // (`true`) or whose state now differs from their state at the reset (`false`).
    #[test]
    fn change_detection_reports_new_and_flipped_voxels(s in session()) {
        let mut t = OccupancyOctree::with_resolution(s.resolution).unwrap();
        t.enable_change_detection();
        let c = &s.scans[0];
        let u = t.insert_point_cloud(&c.points, c.origin, s.max_range).unwrap();
        let mut all: Vec<(OcTreeKey, bool)> =
            u.free.iter().chain(&u.occupied).map(|k| (*k, true)).collect();
        all.sort();
        prop_assert!(!all.is_empty());
        prop_assert_eq!(t.changed_keys(), all);

        t.reset_change_detection();
        prop_assert!(t.changed_keys().is_empty());
        let at_reset = t.clone();
        let mut touched = BTreeSet::new();
        for (i, c) in s.scans[1..].iter().enumerate() {
            let u = t.insert_point_cloud(&c.points, c.origin, s.max_range).unwrap();
            touched.extend(u.free.iter().chain(&u.occupied).copied());
            let mut expected = Vec::new();
            for &k in &touched {
                let now = state(&t, k);
                prop_assert!(now.is_some(), "an updated voxel is unknown");
                match state(&at_reset, k) {
                    None => expected.push((k, true)),
                    Some(before) if Some(before) != now => expected.push((k, false)),
                    Some(_) => {}
                }
            }
            prop_assert_eq!(t.changed_keys(), expected, "after scan {}", i + 1);
        }
    }
}

/// One hit or miss at `key` on `a` key by key and on `b` through the batched update; the
/// change records must agree.
fn step(
    a: &mut OccupancyOctree,
    b: &mut OccupancyOctree,
    key: OcTreeKey,
    hit: bool,
) -> Vec<(OcTreeKey, bool)> {
    a.update_occupied(key, hit);
    let u = if hit {
        ScanUpdate {
            free: vec![],
            occupied: vec![key],
        }
    } else {
        ScanUpdate {
            free: vec![key],
            occupied: vec![],
        }
    };
    b.apply_update(&u);
    assert!(a.to_ot_bytes() == b.to_ot_bytes());
    assert_eq!(a.changed_keys(), b.changed_keys());
    a.changed_keys()
}

#[test]
fn change_detection_cancels_flips_back_and_treats_pruned_voxels_as_known() {
    let mut a = OccupancyOctree::with_resolution(0.1).unwrap();
    let k = OcTreeKey([32770, 32771, 32772]);
    a.update_occupied(k, false); // free, −0.405
    let mut b = a.clone();
    a.enable_change_detection();
    b.enable_change_detection();
    assert_eq!(step(&mut a, &mut b, k, true), vec![(k, false)]); // +0.442: occupied
    assert_eq!(step(&mut a, &mut b, k, false), vec![(k, false)]); // +0.037: still occupied
    assert_eq!(step(&mut a, &mut b, k, false), vec![]); // −0.368: free again, cancelled
    // A new voxel stays new whatever it does next.
    let j = OcTreeKey([40000, 30000, 32768]);
    assert_eq!(step(&mut a, &mut b, j, true), vec![(j, true)]);
    step(&mut a, &mut b, j, false);
    assert_eq!(step(&mut a, &mut b, j, false), vec![(j, true)]); // flipped to free
    a.reset_change_detection();
    b.reset_change_detection();
    // A free block of eight voxels, pruned; a hit on one of them expands it: that voxel is
    // known (not new) and flips, its siblings are untouched.
    let block: Vec<OcTreeKey> = (0..8u16)
        .map(|i| OcTreeKey([20000 + (i & 1), 20000 + (i >> 1 & 1), 20000 + (i >> 2 & 1)]))
        .collect();
    for &x in &block {
        step(&mut a, &mut b, x, false);
    }
    assert_eq!(
        a.search(block[3]).unwrap().1,
        15,
        "the block should be pruned"
    );
    a.reset_change_detection();
    b.reset_change_detection();
    assert_eq!(
        step(&mut a, &mut b, block[5], true),
        vec![(block[5], false)]
    );
    assert_eq!(a.search(block[3]).unwrap().1, 16);
}

// ---------------------------------------------------------------------------------------------
// 6. Bad clouds and other bad input.

#[test]
fn non_finite_clouds_are_refused_and_leave_the_tree_unchanged() {
    let good = vec![[1.0f32, 0.5, 0.2], [-0.7, 1.2, 0.0], [0.3, -1.1, 0.4]];
    let mut tree = OccupancyOctree::with_resolution(0.1).unwrap();
    tree.insert_point_cloud(&good, [0.0; 3], -1.0).unwrap();
    tree.enable_change_detection();
    let before = tree.to_ot_bytes();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for axis in 0..3 {
            for max_range in [-1.0, 2.5] {
                let mut pts = good.clone();
                pts[2][axis] = bad;
                match tree.insert_point_cloud(&pts, [0.1, 0.0, 0.0], max_range) {
                    Err(Error::InvalidValue { index, .. }) => assert_eq!(index, "point 2"),
                    other => panic!("a {bad} point: {other:?}"),
                }
                assert!(tree.to_ot_bytes() == before);
                let mut origin = [0.1f32, 0.0, 0.0];
                origin[axis] = bad;
                match tree.insert_point_cloud(&good, origin, max_range) {
                    Err(Error::InvalidValue { what, .. }) => assert!(what.contains("origin")),
                    other => panic!("a {bad} origin: {other:?}"),
                }
                assert!(tree.to_ot_bytes() == before);
            }
        }
    }
    assert!(tree.changed_keys().is_empty());
    // Control: the good cloud does change it.
    tree.insert_point_cloud(&good, [0.1, 0.0, 0.0], -1.0)
        .unwrap();
    assert!(tree.to_ot_bytes() != before);
}

fn semantic_state(t: &SemanticOctree) -> (Vec<u8>, String, usize) {
    (
        t.to_color_ot_bytes(&LabelPalette::hashed()),
        t.leaf_dump_with(|d| format!(" {:?}", d.votes)),
        t.size(),
    )
}

#[test]
fn bad_labelled_clouds_are_refused_and_leave_the_tree_unchanged() {
    let mut tree = SemanticOctree::new(KeyCoder::new(0.1).unwrap(), params());
    let cloud = |points: Vec<[f32; 3]>, labels: Option<Vec<u8>>| PointCloud {
        origin: [0.0, 0.0, 0.0],
        points,
        labels,
    };
    let pts = vec![[1.0f32, 0.5, 0.2], [-0.7, 1.2, 0.0], [0.3, -1.1, 0.4]];
    tree.insert_labelled_cloud(&cloud(pts.clone(), Some(vec![1, 2, 3])), -1.0)
        .unwrap();
    let before = semantic_state(&tree);
    let check = |tree: &mut SemanticOctree, c: PointCloud, ok: &dyn Fn(&Error) -> bool| {
        match tree.insert_labelled_cloud(&c, -1.0) {
            Err(e) => assert!(ok(&e), "unexpected error {e}"),
            Ok(()) => panic!("accepted {c:?}"),
        }
        assert!(semantic_state(tree) == before, "changed by {c:?}");
    };
    check(&mut tree, cloud(pts.clone(), None), &|e| {
        matches!(e, Error::Config(_))
    });
    for n in [0, 2, 4] {
        check(&mut tree, cloud(pts.clone(), Some(vec![0; n])), &|e| {
            matches!(e, Error::Shape { .. })
        });
    }
    for bad in [LABEL_SLOTS as u8, 200, 255] {
        check(
            &mut tree,
            cloud(pts.clone(), Some(vec![0, bad, 0])),
            &|e| matches!(e, Error::OutOfRange { index, bound, .. } if *index == bad as usize && *bound == LABEL_SLOTS),
        );
    }
    let mut nan = pts.clone();
    nan[1][2] = f32::NAN;
    check(&mut tree, cloud(nan, Some(vec![1, 2, 3])), &|e| {
        matches!(e, Error::InvalidValue { .. })
    });
    let mut c = cloud(pts.clone(), Some(vec![1, 2, 3]));
    c.origin[0] = f32::INFINITY;
    check(&mut tree, c, &|e| matches!(e, Error::InvalidValue { .. }));
    // Control: the highest label is accepted and does change the tree.
    let top = (LABEL_SLOTS - 1) as u8;
    tree.insert_labelled_cloud(&cloud(pts, Some(vec![top; 3])), -1.0)
        .unwrap();
    assert!(semantic_state(&tree) != before);
}

#[test]
fn depth_images_of_the_wrong_size_are_shape_errors() {
    let k = Intrinsics::centred(4, 3, 2.0);
    let pose = RigidTransform::from_quaternion([0.0; 3], [0.0, 0.0, 0.0, 1.0]).unwrap();
    let run = |depth: &[f32], labels: Option<&[u8]>| {
        back_project(depth, labels, &k, DepthKind::ZDepth, &pose, 10.0, 1)
    };
    for n in [0, 1, 11, 13, 24] {
        match run(&vec![1.0; n], None) {
            Err(Error::Shape { what, found, .. }) => {
                assert_eq!(what, "depth image");
                assert_eq!(found, n.to_string());
            }
            other => panic!("{n} pixels: {other:?}"),
        }
    }
    for n in [0, 11, 13] {
        match run(&[1.0; 12], Some(&vec![0; n])) {
            Err(Error::Shape { what, .. }) => assert_eq!(what, "label image"),
            other => panic!("{n} labels: {other:?}"),
        }
    }
    let ok = run(&[1.0; 12], Some(&[7; 12])).unwrap();
    assert_eq!(ok.points.len(), 12);
    assert_eq!(ok.labels.as_deref(), Some(&[7u8; 12][..]));
}

const SCANS: &str = "# comment\nresolution 0.1\nmax_range 4\nscans 1\nscan origin 0 0 0 points 2\n1 0 0 3\n0 1 0 4\n";

#[test]
fn malformed_scan_files_are_parse_errors_naming_the_line() {
    let good = ScanFile::parse(SCANS, SOURCE).unwrap();
    assert_eq!(good.scans[0].points.len(), 2);
    let edit = |from: &str, to: &str| {
        assert!(SCANS.contains(from));
        SCANS.replacen(from, to, 1)
    };
    let cases: Vec<(String, &str)> = vec![
        (String::new(), "missing `resolution`"),
        (edit("resolution 0.1\n", ""), "line 2"),
        (edit("resolution 0.1", "resolution abc"), "line 2"),
        (edit("resolution 0.1", "resolution NaN"), "line 2"),
        (edit("max_range 4", "max_range inf"), "line 3"),
        (edit("scans 1", "scans 1.5"), "line 4"),
        (edit("scans 1", "scans -1"), "line 4"),
        (edit("scans 1", "scans 2"), "fewer scans"),
        // Counts far beyond the file's length must not be trusted (no huge allocation).
        (edit("scans 1", "scans 1e18"), "fewer scans"),
        (edit("scans 1", "scans 1e15"), "fewer scans"),
        (edit("points 2", "points 1000000000000000"), "fewer points"),
        (
            edit("points 2", "points 18446744073709551615"),
            "fewer points",
        ),
        (edit("points 2", "points 3"), "fewer points"),
        (edit("points 2", "points 1"), "line 7"),
        (edit("points 2", "points -1"), "line 5"),
        (edit("origin 0 0 0", "origin 0 0"), "line 5"),
        (edit("origin 0 0 0", "origin 0 0 x"), "line 5"),
        (
            edit("origin 0 0 0", "origin NaN 0 0"),
            "line 5: non-finite scan origin",
        ),
        (
            edit("origin 0 0 0", "origin 0 inf 0"),
            "line 5: non-finite scan origin",
        ),
        (edit("scan origin", "scan orgin"), "line 5"),
        (edit("1 0 0 3", "1 0 3"), "line 6"),
        (edit("1 0 0 3", "1 0 0 3 9"), "line 6"),
        (edit("1 0 0 3", "1 0 0 256"), "line 6"),
        (edit("1 0 0 3", "1 0 0 -1"), "line 6"),
        (edit("1 0 0 3", "1 x 0 3"), "line 6"),
        (edit("1 0 0 3", "NaN 0 0 3"), "line 6"),
        (edit("0 1 0 4", "0 1 -inf 4"), "line 7"),
        (format!("{SCANS}0 0 1 5\n"), "line 8"),
    ];
    for (text, expected) in cases {
        let m = parse_message(ScanFile::parse(&text, SOURCE));
        assert!(
            m.contains(expected),
            "{text:?}: {m:?} should say {expected:?}"
        );
    }
}

fn scan_file() -> impl Strategy<Value = ScanFile> {
    let point = (prop::array::uniform3(-5.0f32..5.0), any::<u8>());
    (
        prop::sample::select(vec![0.05, 0.1, 0.2]),
        prop::sample::select(vec![-1.0, 2.5]),
        prop::collection::vec(
            (
                prop::array::uniform3(-5.0f32..5.0),
                prop::collection::vec(point, 0..6),
            ),
            0..4,
        ),
    )
        .prop_map(|(resolution, max_range, scans)| ScanFile {
            resolution,
            max_range,
            scans: scans
                .into_iter()
                .map(|(origin, pts)| PointCloud {
                    origin,
                    points: pts.iter().map(|p| p.0).collect(),
                    labels: Some(pts.iter().map(|p| p.1).collect()),
                })
                .collect(),
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// A cut anywhere is a parse error, except a cut inside the file's last word (the last
    /// label), which reads as the file with that shorter label.
    #[test]
    fn truncated_scan_files_never_panic(file in scan_file(), cut in any::<Index>()) {
        let text = file.to_text();
        prop_assert_eq!(ScanFile::parse(&text, SOURCE).unwrap(), file);
        let cut = cut.index(text.len() + 1);
        match ScanFile::parse(&text[..cut], SOURCE) {
            Ok(g) => prop_assert_eq!(g.to_text(), format!("{}\n", text[..cut].trim_end())),
            Err(Error::Parse { source_name, .. }) => prop_assert_eq!(source_name, SOURCE),
            Err(e) => prop_assert!(false, "not a parse error: {}", e),
        }
    }

    #[test]
    fn corrupted_scan_file_lines_never_panic(
        file in scan_file(),
        line in any::<Index>(),
        junk in "[ -~]{0,40}",
    ) {
        let text = file.to_text();
        let mut lines: Vec<&str> = text.lines().collect();
        let i = line.index(lines.len());
        lines[i] = &junk;
        let corrupted = lines.join("\n");
        match ScanFile::parse(&corrupted, SOURCE) {
            Ok(g) => prop_assert_eq!(g.scans.len(), file.scans.len()),
            Err(Error::Parse { source_name, .. }) => prop_assert_eq!(source_name, SOURCE),
            Err(e) => prop_assert!(false, "not a parse error: {}", e),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 7. Atomic writes.

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn writes_are_atomic_and_leave_no_temporary_files() {
    let scans = ScanFile::parse(SCANS, SOURCE).unwrap();
    let mut tree = OccupancyOctree::with_resolution(0.1).unwrap();
    let mut sem = SemanticOctree::new(*tree.coder(), params());
    for c in &scans.scans {
        tree.insert_point_cloud(&c.points, c.origin, scans.max_range)
            .unwrap();
        sem.insert_labelled_cloud(c, scans.max_range).unwrap();
    }
    let palette = LabelPalette::hashed();
    type Writer<'a> = Box<dyn Fn(&Path) -> actinf::Result<()> + 'a>;
    let writers: Vec<(&str, Writer, Vec<u8>)> = vec![
        (
            "a.bt",
            Box::new(|p: &Path| tree.write_bt(p)),
            tree.to_bt_bytes(),
        ),
        (
            "a.ot",
            Box::new(|p: &Path| tree.write_ot(p)),
            tree.to_ot_bytes(),
        ),
        (
            "c.ot",
            Box::new(|p: &Path| sem.write_color_ot(p, &palette)),
            sem.to_color_ot_bytes(&palette),
        ),
        (
            "s.txt",
            Box::new(|p: &Path| scans.write(p)),
            scans.to_text().into_bytes(),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    // Into a directory that does not exist: an I/O error, nothing created.
    for (name, write, _) in &writers {
        let bad = dir.path().join("missing").join(name);
        assert!(matches!(write(&bad), Err(Error::Io { .. })), "{name}");
        assert!(!dir.path().join("missing").exists());
        assert!(
            listing(dir.path()).is_empty(),
            "{name}: {:?}",
            listing(dir.path())
        );
    }
    // Onto an existing directory: the rename fails, the temporary file is removed.
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for (_, write, _) in &writers {
        assert!(matches!(
            write(&dir.path().join("sub")),
            Err(Error::Io { .. })
        ));
        assert_eq!(listing(dir.path()), vec!["sub".to_string()]);
        assert!(dir.path().join("sub").is_dir());
    }
    std::fs::remove_dir(dir.path().join("sub")).unwrap();
    // Successful writes, twice (the second replaces the first): only the files remain.
    for _ in 0..2 {
        for (name, write, bytes) in &writers {
            write(&dir.path().join(name)).unwrap();
            assert!(
                std::fs::read(dir.path().join(name)).unwrap() == *bytes,
                "{name}"
            );
        }
    }
    assert_eq!(listing(dir.path()), vec!["a.bt", "a.ot", "c.ot", "s.txt"]);
    // And they read back.
    let p = dir.path();
    assert_eq!(
        OccupancyOctree::read_ot(p.join("a.ot"), params())
            .unwrap()
            .leaf_dump(),
        tree.leaf_dump()
    );
    let mut ml = tree.clone();
    ml.to_max_likelihood();
    assert_eq!(
        OccupancyOctree::read_bt(p.join("a.bt"), params())
            .unwrap()
            .leaf_dump(),
        ml.leaf_dump()
    );
    assert_eq!(
        SemanticOctree::read_color_ot(p.join("c.ot"), params(), &palette)
            .unwrap()
            .size(),
        sem.size()
    );
    assert_eq!(ScanFile::read(p.join("s.txt")).unwrap(), scans);
    // Reading a missing file is an I/O error naming it.
    match OccupancyOctree::read_bt(p.join("nope.bt"), params()) {
        Err(Error::Io { path, .. }) => assert!(path.ends_with("nope.bt")),
        other => panic!("{:?}", other.map(|t| t.size())),
    }
}

#[test]
fn an_inner_bt_node_without_children_and_a_zero_resolution_scan_file_are_refused() {
    use actinf::generative::map::header::{BINARY_HEADER, write_header};
    // Root: child 0 "has children" (0b11); that child then announces none.
    let mut bytes = write_header(BINARY_HEADER, "OcTree", 2, 0.1);
    bytes.extend_from_slice(&[0b11, 0, 0, 0]);
    let e = parse_message(OccupancyOctree::from_bt_bytes(&bytes, params(), SOURCE));
    assert!(e.contains("has none"), "{e}");
    // The same child with one occupied leaf below reads.
    let mut ok = write_header(BINARY_HEADER, "OcTree", 3, 0.1);
    ok.extend_from_slice(&[0b11, 0, 0b10, 0]);
    assert_eq!(
        OccupancyOctree::from_bt_bytes(&ok, params(), SOURCE)
            .unwrap()
            .size(),
        3
    );
    for res in ["0", "-0.1"] {
        let text = format!("resolution {res}\nmax_range 4\nscans 0\n");
        let e = parse_message(ScanFile::parse(&text, SOURCE));
        assert!(e.contains("must be > 0"), "{e}");
    }
}
