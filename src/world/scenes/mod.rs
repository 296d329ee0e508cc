//! The built-in scenes: the warehouse of paper 003, the procedural apartments of
//! papers 000/002 and the 7×7 m room of paper 001, plus a small builder used by all three.

mod apartment;
mod room;
mod warehouse;

pub use apartment::{APARTMENT_TEST, APARTMENT_TRAIN, Split, apartment};
pub use room::room;
pub use warehouse::{AISLE_LOOP, warehouse};

use super::material::{Material, SemanticClass};
use super::scene::{Object, Scene};
use crate::{Error, Result};
use std::collections::BTreeMap;

/// Wall thickness used by the generators (m).
pub const WALL: f64 = 0.1;

/// Looks a scene up by name: `warehouse`, `room`, `apartment-train-<i>`, `apartment-test-<i>`.
pub fn by_name(name: &str) -> Result<Scene> {
    let unknown = || Error::InvalidValue {
        what: "scene name".into(),
        index: "-".into(),
        value: name.into(),
        reason: "expected warehouse, room, apartment-train-<i> or apartment-test-<i>".into(),
    };
    match name {
        "warehouse" => Ok(warehouse()),
        "room" => Ok(room()),
        _ => {
            let (split, rest) = if let Some(r) = name.strip_prefix("apartment-train-") {
                (Split::Train, r)
            } else if let Some(r) = name.strip_prefix("apartment-test-") {
                (Split::Test, r)
            } else {
                return Err(unknown());
            };
            let i: usize = rest.parse().map_err(|_| unknown())?;
            apartment(split, i)
        }
    }
}

/// Incremental scene construction.
pub(crate) struct Builder {
    pub scene: Scene,
}

impl Builder {
    pub fn new(name: &str, bounds: [f64; 4], ceiling_height: f64) -> Self {
        Self {
            scene: Scene {
                name: name.into(),
                bounds,
                ceiling_height,
                floor: "floor".into(),
                ceiling: "ceiling".into(),
                materials: BTreeMap::new(),
                objects: Vec::new(),
            },
        }
    }
    pub fn material(&mut self, name: &str, m: Material) -> &mut Self {
        self.scene.materials.insert(name.into(), m);
        self
    }
    pub fn boxed(
        &mut self,
        class: SemanticClass,
        material: &str,
        x: [f64; 2],
        y: [f64; 2],
        z: [f64; 2],
    ) -> &mut Self {
        self.scene
            .objects
            .push(Object::aabb(class, material, x, y, z));
        self
    }
    /// A full-height wall of thickness [`WALL`] along x at `y` (centre line), from `x0` to `x1`.
    pub fn wall_x(&mut self, y: f64, x0: f64, x1: f64, material: &str) -> &mut Self {
        let h = self.scene.ceiling_height;
        self.boxed(
            SemanticClass::Wall,
            material,
            [x0, x1],
            [y - WALL / 2.0, y + WALL / 2.0],
            [0.0, h],
        )
    }
    /// A full-height wall along y at `x`, from `y0` to `y1`.
    pub fn wall_y(&mut self, x: f64, y0: f64, y1: f64, material: &str) -> &mut Self {
        let h = self.scene.ceiling_height;
        self.boxed(
            SemanticClass::Wall,
            material,
            [x - WALL / 2.0, x + WALL / 2.0],
            [y0, y1],
            [0.0, h],
        )
    }
    /// Four boundary walls just inside `bounds`, one material each.
    pub fn enclosure(&mut self, mats: [&str; 4]) -> &mut Self {
        let [x0, y0, x1, y1] = self.scene.bounds;
        let t = WALL / 2.0;
        self.wall_x(y0 + t, x0, x1, mats[0])
            .wall_y(x1 - t, y0 + WALL, y1 - WALL, mats[1])
            .wall_x(y1 - t, x0, x1, mats[2])
            .wall_y(x0 + t, y0 + WALL, y1 - WALL, mats[3])
    }
    pub fn finish(mut self) -> Scene {
        self.scene
            .validate()
            .expect("built-in scene generators produce valid scenes");
        self.scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::OccupancyGrid;

    #[test]
    fn builtin_scenes_valid_connected_and_roundtrip() {
        for name in ["warehouse", "room", "apartment-train-0", "apartment-test-3"] {
            let s = by_name(name).unwrap();
            let back = Scene::from_json_str(&s.to_json(), name).unwrap();
            assert_eq!(s, back);
            let g = OccupancyGrid::from_scene(&s, 0.05, 0.18).unwrap();
            assert_eq!(g.count_components(), 1, "{name}");
        }
        assert!(by_name("castle").is_err());
        assert!(by_name("apartment-train-x").is_err());
    }
}
