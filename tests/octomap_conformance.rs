//! Our octree against OctoMap 1.9.7 itself. The fixtures in `tests/fixtures/octomap/` were
//! made by `scripts/octomap/generate.sh`: the scans (four frames of the 7 × 7 m room, and
//! hand-made edge cases for the ray traversal), and what OctoMap's `insertPointCloud`,
//! `write`, `writeBinary` and `read` made of them. Nothing here needs OctoMap installed.

use actinf::generative::map::{
    LabelPalette, OccupancyOctree, OccupancyParams, ScanFile, SemanticOctree, leaves::format_g9,
};
use std::path::PathBuf;

fn case(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/octomap")
        .join(name)
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn text(path: PathBuf) -> String {
    String::from_utf8(read(path)).unwrap()
}

fn built(name: &str) -> (ScanFile, OccupancyOctree) {
    let scans = ScanFile::read(case(name).join("scans.txt")).unwrap();
    let mut tree = OccupancyOctree::with_resolution(scans.resolution).unwrap();
    for c in &scans.scans {
        tree.insert_point_cloud(&c.points, c.origin, scans.max_range)
            .unwrap();
    }
    (scans, tree)
}

fn stats(name: &str) -> (usize, usize) {
    let t = text(case(name).join("reference_stats.txt"));
    let field = |k: &str| -> usize {
        t.lines()
            .find_map(|l| l.strip_prefix(k).map(|v| v.trim().parse().unwrap()))
            .unwrap()
    };
    (field("size "), field("leafs "))
}

#[test]
fn trees_equal_octomaps_byte_for_byte() {
    for name in ["edge", "room"] {
        let (_, tree) = built(name);
        let (size, leaves) = stats(name);
        assert_eq!(
            (tree.size(), tree.num_leaves()),
            (size, leaves),
            "{name}: node and leaf counts"
        );
        // The .ot holds every node's log-odds and the whole structure, in OctoMap's order.
        assert!(
            tree.to_ot_bytes() == read(case(name).join("reference.ot")),
            "{name}: .ot differs"
        );
        assert!(
            tree.to_bt_bytes() == read(case(name).join("reference.bt")),
            "{name}: .bt differs"
        );
    }
}

#[test]
fn leaves_equal_octomaps_leaf_for_leaf() {
    let (_, mut tree) = built("edge");
    assert_eq!(
        tree.leaf_dump(),
        text(case("edge").join("reference_leaves.txt"))
    );
    tree.to_max_likelihood();
    assert_eq!(
        tree.leaf_dump(),
        text(case("edge").join("reference_ml_leaves.txt"))
    );
}

#[test]
fn files_written_by_octomap_read_back_identically() {
    let p = OccupancyParams::default();
    for name in ["edge", "room"] {
        let (_, tree) = built(name);
        let ot = OccupancyOctree::read_ot(case(name).join("reference.ot"), p).unwrap();
        assert_eq!(ot.leaf_dump(), tree.leaf_dump(), "{name}: .ot read");
        assert_eq!(ot.to_ot_bytes(), read(case(name).join("reference.ot")));
        let bt = OccupancyOctree::read_bt(case(name).join("reference.bt"), p).unwrap();
        let mut ml = tree.clone();
        ml.to_max_likelihood();
        assert_eq!(bt.leaf_dump(), ml.leaf_dump(), "{name}: .bt read");
        assert_eq!(bt.to_bt_bytes(), read(case(name).join("reference.bt")));
    }
}

#[test]
fn semantic_trees_round_trip_through_octomaps_color_octree() {
    let palette = LabelPalette::hashed();
    let scans = ScanFile::read(case("edge").join("scans.txt")).unwrap();
    let (_, occupancy) = built("edge");
    let mut tree = SemanticOctree::new(*occupancy.coder(), *occupancy.params());
    for c in &scans.scans {
        tree.insert_labelled_cloud(c, scans.max_range).unwrap();
    }
    // Occupancy is untouched by the labels: every OcTree leaf has its value here.
    for leaf in occupancy.leaves() {
        let (id, _) = tree.search(leaf.key).unwrap();
        assert_eq!(tree.data(id).log_odds, occupancy.data(leaf.id).0);
    }
    // OctoMap read our ColorOcTree file (`dump`) as we mean it.
    let ours = tree.leaf_dump_with(|d| {
        let c = palette.color(d.label());
        format!(" {} {} {}", c[0], c[1], c[2])
    });
    assert_eq!(ours, text(case("edge").join("ours_color_octomap.txt")));
    // And we read OctoMap's colour file: same occupancy, colours back to labels.
    let theirs = SemanticOctree::read_color_ot(
        case("edge").join("reference_color.ot"),
        OccupancyParams::default(),
        &palette,
    )
    .unwrap();
    let dump = theirs.leaf_dump_with(|d| {
        let c = palette.color(d.label());
        format!(" {} {} {}", c[0], c[1], c[2])
    });
    assert_eq!(dump, text(case("edge").join("reference_color_leaves.txt")));
    assert_eq!(format_g9(occupancy.params().hit), "0.847297847");
}
