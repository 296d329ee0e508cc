//! The 7 × 7 m room with five obstacles (the setting of paper 001, semantic OctoMap SLAM).

use super::{Builder, WALL};
use crate::world::material::{Material, Pattern, SemanticClass};
use crate::world::scene::Scene;

/// The 7 × 7 m room (interior `[0.1, 7.1]²`) with five obstacles of distinct classes and colours.
///
/// `objects[0..4]` are the walls, `objects[4..9]` the obstacles.
pub fn room() -> Scene {
    let s = 7.0 + 2.0 * WALL;
    let mut b = Builder::new("room", [0.0, 0.0, s, s], 2.6);
    b.material(
        "floor",
        Material::patterned(
            [150, 140, 120],
            [120, 110, 95],
            Pattern::Checker { cell: 0.5 },
        ),
    )
    .material("ceiling", Material::solid([235, 235, 230]));
    let walls = [
        ("wall_s", [200, 190, 170], 11),
        ("wall_e", [170, 190, 200], 12),
        ("wall_n", [190, 200, 170], 13),
        ("wall_w", [205, 175, 175], 14),
    ];
    for (name, c, seed) in walls {
        b.material(
            name,
            Material::patterned(
                c,
                c,
                Pattern::Noise {
                    cell: 0.4,
                    amp: 0.12,
                    seed,
                },
            ),
        );
    }
    b.enclosure(["wall_s", "wall_e", "wall_n", "wall_w"]);
    b.material("table", Material::solid([140, 90, 50]))
        .material(
            "cabinet",
            Material::patterned(
                [60, 90, 150],
                [30, 40, 60],
                Pattern::HBands {
                    period: 0.45,
                    width: 0.04,
                },
            ),
        )
        .material("sofa", Material::solid([160, 40, 50]))
        .material(
            "crate",
            Material::patterned(
                [190, 160, 60],
                [120, 90, 30],
                Pattern::VBands {
                    period: 0.2,
                    width: 0.05,
                },
            ),
        )
        .material("pillar", Material::solid([90, 90, 95]));
    b.boxed(
        SemanticClass::Table,
        "table",
        [1.5, 2.7],
        [1.5, 2.3],
        [0.0, 0.75],
    )
    .boxed(
        SemanticClass::Shelf,
        "cabinet",
        [5.6, 7.0],
        [0.6, 1.1],
        [0.0, 1.8],
    )
    .boxed(
        SemanticClass::Seat,
        "sofa",
        [4.4, 6.4],
        [5.8, 6.7],
        [0.0, 0.85],
    )
    .boxed(
        SemanticClass::Obstacle,
        "crate",
        [3.0, 3.6],
        [3.6, 4.2],
        [0.0, 0.6],
    )
    .boxed(
        SemanticClass::Obstacle,
        "pillar",
        [1.0, 1.4],
        [5.0, 5.4],
        [0.0, 2.6],
    );
    b.finish()
}
