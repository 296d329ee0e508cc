//! The warehouse of paper 003: four aisles separated by three rows of identical racks,
//! with cross aisles that close loops. Racks share one material and shape, so views in
//! different aisles alias; only the walls (colours, posters, a door) tell places apart.

use super::{Builder, WALL};
use crate::world::material::{Material, Pattern, SemanticClass};
use crate::world::scene::Scene;

/// Rack unit length along the aisle (m).
pub const RACK_UNIT: f64 = 2.5;
/// Rack depth (m).
pub const RACK_DEPTH: f64 = 1.0;
/// Rack height (m).
pub const RACK_HEIGHT: f64 = 2.2;
/// y centres of the three rack rows (m).
pub const RACK_ROWS: [f64; 3] = [3.6, 6.6, 9.6];

/// A closed route through all four aisles (serpentine, back along the west cross
/// aisle), as in paper 003's recordings around the racks.
pub const AISLE_LOOP: [(f64, f64); 8] = [
    (1.5, 1.6),
    (16.7, 1.6),
    (16.7, 5.1),
    (1.5, 5.1),
    (1.5, 8.1),
    (16.7, 8.1),
    (16.7, 11.6),
    (1.5, 11.6),
];

/// The warehouse: an 18.2 × 13.2 m hall, three rack rows of 2 × 2 identical units
/// (x ∈ [3, 8] and [10, 15]), giving four long aisles and three cross aisles.
pub fn warehouse() -> Scene {
    let mut b = Builder::new("warehouse", [0.0, 0.0, 18.2, 13.2], 3.5);
    materials(&mut b);
    b.enclosure(["wall_s", "wall_e", "wall_n", "wall_w"]);
    racks(&mut b);
    landmarks(&mut b);
    b.finish()
}

/// The floor, ceiling, rack and upright materials, and one faintly textured colour per
/// wall.
fn materials(b: &mut Builder) {
    b.material(
        "floor",
        Material::patterned(
            [128, 128, 124],
            [0; 3],
            Pattern::Noise {
                cell: 0.6,
                amp: 0.06,
                seed: 3,
            },
        ),
    )
    .material("ceiling", Material::solid([210, 210, 215]))
    .material(
        "rack",
        Material::patterned(
            [176, 134, 82],
            [230, 110, 20],
            Pattern::HBands {
                period: 0.55,
                width: 0.07,
            },
        ),
    )
    .material("upright", Material::solid([30, 70, 160]));
    let walls = [
        ("wall_s", [185, 185, 180], 21),
        ("wall_e", [200, 195, 150], 22),
        ("wall_n", [170, 180, 190], 23),
        ("wall_w", [190, 170, 160], 24),
    ];
    for (name, c, seed) in walls {
        b.material(
            name,
            Material::patterned(
                c,
                c,
                Pattern::Noise {
                    cell: 1.0,
                    amp: 0.05,
                    seed,
                },
            ),
        );
    }
}

/// The three rack rows of 2 × 2 identical units, each a shelf block between two uprights.
fn racks(b: &mut Builder) {
    for &yc in &RACK_ROWS {
        for x0 in [3.0, 10.0] {
            for k in 0..2 {
                let xa = x0 + k as f64 * RACK_UNIT;
                let y = [yc - RACK_DEPTH / 2.0, yc + RACK_DEPTH / 2.0];
                b.boxed(
                    SemanticClass::Rack,
                    "rack",
                    [xa + 0.08, xa + RACK_UNIT - 0.08],
                    y,
                    [0.0, RACK_HEIGHT],
                );
                b.boxed(
                    SemanticClass::Rack,
                    "upright",
                    [xa, xa + 0.08],
                    y,
                    [0.0, RACK_HEIGHT + 0.05],
                );
                b.boxed(
                    SemanticClass::Rack,
                    "upright",
                    [xa + RACK_UNIT - 0.08, xa + RACK_UNIT],
                    y,
                    [0.0, RACK_HEIGHT + 0.05],
                );
            }
        }
    }
}

/// Posters on the four walls (not blocking: they start above the robot) and a door.
fn landmarks(b: &mut Builder) {
    // Landmarks on the walls: posters (not blocking: they start above the robot) and a door.
    let posters = [
        ("poster_red", [200, 40, 40], [4.0, 5.2], 'S'),
        ("poster_green", [40, 160, 60], [12.0, 13.0], 'N'),
        ("poster_yellow", [230, 200, 30], [5.0, 6.2], 'E'),
        ("poster_purple", [120, 50, 160], [8.5, 9.5], 'W'),
    ];
    let t = WALL;
    for (name, c, span, side) in posters {
        b.material(name, Material::solid(c));
        let z = [1.0, 1.9];
        match side {
            'S' => b.boxed(SemanticClass::Wall, name, span, [t, t + 0.02], z),
            'N' => b.boxed(
                SemanticClass::Wall,
                name,
                span,
                [13.2 - t - 0.02, 13.2 - t],
                z,
            ),
            'E' => b.boxed(
                SemanticClass::Wall,
                name,
                [18.2 - t - 0.02, 18.2 - t],
                span,
                z,
            ),
            _ => b.boxed(SemanticClass::Wall, name, [t, t + 0.02], span, z),
        };
    }
    b.material(
        "door",
        Material::patterned(
            [110, 70, 40],
            [60, 40, 20],
            Pattern::VBands {
                period: 1.2,
                width: 0.08,
            },
        ),
    );
    b.boxed(
        SemanticClass::Door,
        "door",
        [16.0, 17.2],
        [t, t + 0.03],
        [0.0, 2.1],
    );
}
