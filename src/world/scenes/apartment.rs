//! Procedural apartments (the settings of papers 000 and 002): a rectangular flat split
//! recursively (binary space partition) into rooms joined by doors, each room with its
//! own rug, poster and furniture. Layouts are indexed by a split (train/test) and an
//! index; the two splits draw from disjoint seed streams, so no test layout is a
//! training layout.

use super::{Builder, WALL};
use crate::world::material::{Material, Pattern, SemanticClass};
use crate::world::occupancy::OccupancyGrid;
use crate::world::scene::Scene;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Dataset split of the procedural apartments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training layouts, indices `0..APARTMENT_TRAIN`.
    Train,
    /// Test layouts, indices `0..APARTMENT_TEST`.
    Test,
}

/// Number of training layouts.
pub const APARTMENT_TRAIN: usize = 800;
/// Number of test layouts.
pub const APARTMENT_TEST: usize = 200;

const DOOR: f64 = 0.9;

#[derive(Clone, Copy)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

/// A door gap: along x (`horizontal` wall at `at`) or along y, spanning `[lo, lo + DOOR]`.
struct Door {
    horizontal: bool,
    at: f64,
    lo: f64,
}

fn snap(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

const PALETTE: [[u8; 3]; 10] = [
    [215, 205, 185],
    [190, 210, 215],
    [220, 190, 190],
    [200, 215, 180],
    [225, 215, 160],
    [185, 185, 215],
    [210, 180, 150],
    [170, 200, 190],
    [230, 230, 225],
    [200, 170, 200],
];

/// Generates apartment `index` of `split`.
///
/// Returns an error if `index` is outside the split. The generator retries with derived
/// seeds until the free space (robot radius 0.18 m, 5 cm grid) is one connected component.
pub fn apartment(split: Split, index: usize) -> Result<Scene> {
    let (count, stream, tag) = match split {
        Split::Train => (APARTMENT_TRAIN, 0x7EA1_0000_0000u64, "train"),
        Split::Test => (APARTMENT_TEST, 0x7E57_0000_0000u64, "test"),
    };
    if index >= count {
        return Err(Error::OutOfRange {
            what: format!("apartment {tag} index"),
            index,
            bound: count,
        });
    }
    for attempt in 0..64u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(stream + ((index as u64) << 8) + attempt);
        let scene = generate(&format!("apartment-{tag}-{index}"), &mut rng);
        let g = OccupancyGrid::from_scene(&scene, 0.05, 0.18)?;
        if g.count_components() == 1 {
            return Ok(scene);
        }
    }
    Err(Error::Numerical(format!(
        "apartment generator found no connected layout for {tag} {index}"
    )))
}

/// One layout from `rng`: the outer walls, the rooms of [`partition`] and their furniture.
fn generate(name: &str, rng: &mut ChaCha8Rng) -> Scene {
    let w = snap(rng.random_range(8.0..13.0));
    let h = snap(rng.random_range(6.0..10.0));
    let mut b = Builder::new(name, [0.0, 0.0, w + 2.0 * WALL, h + 2.0 * WALL], 2.6);
    b.material(
        "floor",
        Material::patterned(
            [160, 130, 95],
            [140, 112, 80],
            Pattern::VBands {
                period: 0.2,
                width: 0.01,
            },
        ),
    )
    .material("ceiling", Material::solid([240, 240, 238]));
    let mut walls = WallMaterials { next: 0 };
    let m: [String; 4] = std::array::from_fn(|_| walls.add(&mut b, rng));
    b.enclosure([&m[0], &m[1], &m[2], &m[3]]);
    // Region edges are wall centre lines; the outer edges are the interior faces.
    let outer = Rect {
        x0: WALL,
        y0: WALL,
        x1: w + WALL,
        y1: h + WALL,
    };
    let (rooms, doors) = partition(&mut b, rng, &mut walls, outer);
    for (k, r) in rooms.iter().enumerate() {
        furnish(&mut b, rng, k, r, &doors);
    }
    b.finish()
}

/// The wall materials of one layout, numbered `wall0`, `wall1`, … in the order drawn.
struct WallMaterials {
    next: usize,
}

impl WallMaterials {
    /// Adds the next wall material (a palette colour with faint noise) and returns its name.
    fn add(&mut self, b: &mut Builder, rng: &mut ChaCha8Rng) -> String {
        let name = format!("wall{}", self.next);
        self.next += 1;
        let c = PALETTE[rng.random_range(0..PALETTE.len())];
        b.material(
            &name,
            Material::patterned(
                c,
                c,
                Pattern::Noise {
                    cell: 0.5,
                    amp: 0.08,
                    seed: rng.random(),
                },
            ),
        );
        name
    }
}

/// Binary space partition of `outer` into rooms: each region (up to depth 3, longer than
/// 4.2 m) is split across its longer side by a wall with one door; returns the rooms and
/// the doors.
fn partition(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    walls: &mut WallMaterials,
    outer: Rect,
) -> (Vec<Rect>, Vec<Door>) {
    let mut doors: Vec<Door> = Vec::new();
    let mut rooms = Vec::new();
    let mut stack = vec![(outer, 0usize)];
    while let Some((r, depth)) = stack.pop() {
        let (rw, rh) = (r.x1 - r.x0, r.y1 - r.y0);
        let longest = rw.max(rh);
        if depth >= 3 || longest < 4.2 || (depth >= 2 && rng.random_bool(0.3)) {
            rooms.push(r);
            continue;
        }
        let vertical = rw >= rh; // wall along y, splitting x
        let (lo, hi) = if vertical { (r.x0, r.x1) } else { (r.y0, r.y1) };
        let Some(at) = split_position(rng, &doors, vertical, lo, hi) else {
            rooms.push(r);
            continue;
        };
        let (span_lo, span_hi) = if vertical { (r.y0, r.y1) } else { (r.x0, r.x1) };
        if span_hi - span_lo < 2.0 {
            rooms.push(r);
            continue;
        }
        let door_lo = snap(rng.random_range(span_lo + 0.4..span_hi - 0.4 - DOOR));
        let mat = walls.add(b, rng);
        if vertical {
            b.wall_y(at, span_lo, door_lo, &mat);
            b.wall_y(at, door_lo + DOOR, span_hi, &mat);
        } else {
            b.wall_x(at, span_lo, door_lo, &mat);
            b.wall_x(at, door_lo + DOOR, span_hi, &mat);
        }
        doors.push(Door {
            horizontal: !vertical,
            at,
            lo: door_lo,
        });
        let (a, c) = if vertical {
            (Rect { x1: at, ..r }, Rect { x0: at, ..r })
        } else {
            (Rect { y1: at, ..r }, Rect { y0: at, ..r })
        };
        stack.push((a, depth + 1));
        stack.push((c, depth + 1));
    }
    (rooms, doors)
}

/// A split position in `[lo, hi]` (35–65 %, up to 20 tries) that does not end in a door
/// gap of the region's boundary walls; `None` when every try clashed.
fn split_position(
    rng: &mut ChaCha8Rng,
    doors: &[Door],
    vertical: bool,
    lo: f64,
    hi: f64,
) -> Option<f64> {
    for _ in 0..20 {
        let c = snap(lo + (hi - lo) * rng.random_range(0.35..0.65));
        let clash = doors
            .iter()
            .any(|d| d.horizontal == vertical && c > d.lo - 0.3 && c < d.lo + DOOR + 0.3);
        if !clash {
            return Some(c);
        }
    }
    None
}

/// Distance-free test: does the box overlap the clearance zone (1 m) of any door?
fn near_door(x: [f64; 2], y: [f64; 2], doors: &[Door]) -> bool {
    doors.iter().any(|d| {
        let (dx, dy) = if d.horizontal {
            ([d.lo - 0.3, d.lo + DOOR + 0.3], [d.at - 1.0, d.at + 1.0])
        } else {
            ([d.at - 1.0, d.at + 1.0], [d.lo - 0.3, d.lo + DOOR + 0.3])
        };
        x[0] < dx[1] && x[1] > dx[0] && y[0] < dy[1] && y[1] > dy[0]
    })
}

/// Furnishes room `k` (its walls' centre lines `r`): a rug, a poster and one to three
/// pieces of furniture against the walls, none in front of a door.
fn furnish(b: &mut Builder, rng: &mut ChaCha8Rng, k: usize, r: &Rect, doors: &[Door]) {
    let inset = WALL / 2.0;
    let (x0, y0, x1, y1) = (r.x0 + inset, r.y0 + inset, r.x1 - inset, r.y1 - inset);
    let inner = Rect { x0, y0, x1, y1 };
    rug(b, rng, k, &inner);
    poster(b, rng, k, &inner, doors);
    // Furniture against the walls.
    let mut placed: Vec<([f64; 2], [f64; 2])> = Vec::new();
    let n = rng.random_range(1..=3);
    for j in 0..n {
        let (class, dims, height, color, pattern) = furniture_kind(rng);
        let mat = format!("furn{k}_{j}");
        let c: [u8; 3] = color.map(|v: u8| v.saturating_add(rng.random_range(0..40)));
        b.material(&mat, Material::patterned(c, c.map(|v| v / 2), pattern));
        if let Some((bx, by)) = place_against_wall(rng, &inner, dims, &placed, doors) {
            b.boxed(class, &mat, bx, by, [0.0, height]);
            placed.push((bx, by));
        }
    }
}

/// A room-specific floor marking (does not block), inset 0.5 m from the walls of rooms
/// larger than 1.6 m each way.
fn rug(b: &mut Builder, rng: &mut ChaCha8Rng, k: usize, r: &Rect) {
    let (x0, y0, x1, y1) = (r.x0, r.y0, r.x1, r.y1);
    let rug = format!("rug{k}");
    let c = PALETTE[rng.random_range(0..PALETTE.len())].map(|v| v / 2 + 40);
    let a = c.map(|v| v / 2 + 60);
    let cell = rng.random_range(0.25..0.6);
    b.material(&rug, Material::patterned(c, a, Pattern::Checker { cell }));
    if x1 - x0 > 1.6 && y1 - y0 > 1.6 {
        b.boxed(
            SemanticClass::Floor,
            &rug,
            [x0 + 0.5, x1 - 0.5],
            [y0 + 0.5, y1 - 0.5],
            [0.0, 0.01],
        );
    }
}

/// A poster centred on one of the four walls of room `k`, left out where it would be
/// near a door.
fn poster(b: &mut Builder, rng: &mut ChaCha8Rng, k: usize, r: &Rect, doors: &[Door]) {
    let (x0, y0, x1, y1) = (r.x0, r.y0, r.x1, r.y1);
    let poster = format!("poster{k}");
    b.material(
        &poster,
        Material::patterned(
            [rng.random(), rng.random(), rng.random()],
            [rng.random(), rng.random(), rng.random()],
            Pattern::HBands {
                period: 0.3,
                width: 0.12,
            },
        ),
    );
    let side = rng.random_range(0..4);
    let (px, py) = match side {
        0 => {
            let cx = (x0 + x1) / 2.0;
            ([cx - 0.4, cx + 0.4], [y0, y0 + 0.02])
        }
        1 => {
            let cx = (x0 + x1) / 2.0;
            ([cx - 0.4, cx + 0.4], [y1 - 0.02, y1])
        }
        2 => {
            let cy = (y0 + y1) / 2.0;
            ([x0, x0 + 0.02], [cy - 0.4, cy + 0.4])
        }
        _ => {
            let cy = (y0 + y1) / 2.0;
            ([x1 - 0.02, x1], [cy - 0.4, cy + 0.4])
        }
    };
    if !near_door(px, py, doors) {
        b.boxed(SemanticClass::Wall, &poster, px, py, [1.1, 1.7]);
    }
}

/// One piece of furniture drawn at random: its class, footprint `(along, across)` the
/// wall (m), height (m), base colour and pattern.
fn furniture_kind(rng: &mut ChaCha8Rng) -> (SemanticClass, (f64, f64), f64, [u8; 3], Pattern) {
    match rng.random_range(0..4) {
        0 => (
            SemanticClass::Bed,
            (rng.random_range(1.3..1.7), 2.0),
            0.55,
            [200, 200, 230],
            Pattern::Solid,
        ),
        1 => (
            SemanticClass::Seat,
            (rng.random_range(1.6..2.2), 0.9),
            0.85,
            [120, 60, 60],
            Pattern::Solid,
        ),
        2 => (
            SemanticClass::Table,
            (rng.random_range(0.8..1.4), rng.random_range(0.7..1.0)),
            0.75,
            [150, 100, 60],
            Pattern::Solid,
        ),
        _ => (
            SemanticClass::Shelf,
            (rng.random_range(0.8..1.6), 0.4),
            1.8,
            [90, 70, 50],
            Pattern::HBands {
                period: 0.4,
                width: 0.04,
            },
        ),
    }
}

/// A footprint of `dims` against a random wall of the room `r` (up to 10 tries), clear
/// by 0.6 m of the pieces already `placed` and of the doors; `None` when no try fits.
fn place_against_wall(
    rng: &mut ChaCha8Rng,
    r: &Rect,
    dims: (f64, f64),
    placed: &[([f64; 2], [f64; 2])],
    doors: &[Door],
) -> Option<([f64; 2], [f64; 2])> {
    let (x0, y0, x1, y1) = (r.x0, r.y0, r.x1, r.y1);
    for _ in 0..10 {
        let wall = rng.random_range(0..4);
        let (lx, ly) = if wall < 2 {
            (dims.0, dims.1)
        } else {
            (dims.1, dims.0)
        };
        if lx > x1 - x0 - 1.0 || ly > y1 - y0 - 1.0 {
            continue;
        }
        let (bx, by) = match wall {
            0 => {
                let s = rng.random_range(x0..x1 - lx);
                ([s, s + lx], [y0, y0 + ly])
            }
            1 => {
                let s = rng.random_range(x0..x1 - lx);
                ([s, s + lx], [y1 - ly, y1])
            }
            2 => {
                let s = rng.random_range(y0..y1 - ly);
                ([x0, x0 + lx], [s, s + ly])
            }
            _ => {
                let s = rng.random_range(y0..y1 - ly);
                ([x1 - lx, x1], [s, s + ly])
            }
        };
        let overlap = placed.iter().any(|(qx, qy)| {
            bx[0] < qx[1] + 0.6 && bx[1] > qx[0] - 0.6 && by[0] < qy[1] + 0.6 && by[1] > qy[0] - 0.6
        });
        if overlap || near_door(bx, by, doors) {
            continue;
        }
        return Some((bx, by));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apartments_deterministic_split_disjoint_and_multiroom() {
        let a = apartment(Split::Train, 5).unwrap();
        assert_eq!(a, apartment(Split::Train, 5).unwrap());
        let t = apartment(Split::Test, 5).unwrap();
        assert_ne!(a.objects, t.objects);
        assert_ne!(a.objects, apartment(Split::Train, 6).unwrap().objects);
        let walls = a
            .objects
            .iter()
            .filter(|o| o.class == SemanticClass::Wall)
            .count();
        assert!(walls > 4);
        assert!(matches!(
            apartment(Split::Test, APARTMENT_TEST),
            Err(Error::OutOfRange { .. })
        ));
    }
}
