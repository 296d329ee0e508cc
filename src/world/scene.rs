//! The scene model: a floor plan of extruded convex polygons, each with a semantic
//! class, a material and a vertical extent, plus floor and ceiling materials.
//!
//! Scenes load from and save to JSON (format documented in the [module docs](super)).
//! Loading validates everything and reports the first problem as a typed error that
//! names the object, the field and the offending value.

use super::material::{Material, SemanticClass};
use crate::geometry::{Pose2, Vec2, convex_distance, signed_area};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One extruded convex prism: a polygon in the floor plane between heights `z[0]` and `z[1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Semantic class (label image value).
    pub class: SemanticClass,
    /// Name of a material in [`Scene::materials`].
    pub material: String,
    /// Bottom and top height (m), `0 ≤ z[0] < z[1]`.
    pub z: [f64; 2],
    /// Convex polygon vertices `[x, y]` (m); stored counter-clockwise after validation.
    pub polygon: Vec<[f64; 2]>,
}

impl Object {
    /// An axis-aligned box `[x0, x1] × [y0, y1] × [z0, z1]`.
    pub fn aabb(
        class: SemanticClass,
        material: &str,
        x: [f64; 2],
        y: [f64; 2],
        z: [f64; 2],
    ) -> Self {
        Self {
            class,
            material: material.into(),
            z,
            polygon: vec![[x[0], y[0]], [x[1], y[0]], [x[1], y[1]], [x[0], y[1]]],
        }
    }
    /// Vertices as [`Vec2`].
    pub fn vertices(&self) -> Vec<Vec2> {
        self.polygon.iter().map(|p| Vec2::new(p[0], p[1])).collect()
    }
}

/// A complete scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// Floor extent `[min_x, min_y, max_x, max_y]` (m); every object lies inside.
    pub bounds: [f64; 4],
    /// Ceiling height (m).
    pub ceiling_height: f64,
    /// Floor material name.
    pub floor: String,
    /// Ceiling material name.
    pub ceiling: String,
    /// Named materials.
    pub materials: BTreeMap<String, Material>,
    /// The objects.
    pub objects: Vec<Object>,
}

/// Objects whose bottom is below this height block the robot's body (m).
pub const BLOCKING_BELOW: f64 = 0.4;
/// Objects no taller than this (m) can be driven over (rugs, floor markings).
pub const STEP_HEIGHT: f64 = 0.02;

impl Scene {
    /// Parses and validates a scene from JSON text; `source_name` names it in errors.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Scene> {
        let mut scene: Scene = serde_json::from_str(text).map_err(|e| Error::Parse {
            source_name: source_name.into(),
            message: format!("line {} column {}: {e}", e.line(), e.column()),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Loads a scene from a JSON file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let text = crate::io::fsio::read_string(path)?;
        Scene::from_json_str(&text, &path.display().to_string())
    }

    /// Serialises to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("scene serialisation cannot fail")
    }

    /// Saves to a JSON file atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::io::fsio::atomic_write(path, self.to_json().as_bytes())
    }

    /// Validates the scene and orients every polygon counter-clockwise.
    ///
    /// Checks: finite positive bounds and ceiling; known floor/ceiling/object materials
    /// with valid patterns; every polygon has ≥ 3 finite vertices, non-zero area, is
    /// convex and lies inside the bounds; `0 ≤ z[0] < z[1]`.
    pub fn validate(&mut self) -> Result<()> {
        let [x0, y0, x1, y1] = self.bounds;
        if !self.bounds.iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
            return Err(Error::InvalidValue {
                what: format!("scene '{}' bounds", self.name),
                index: "[min_x, min_y, max_x, max_y]".into(),
                value: format!("{:?}", self.bounds),
                reason: "must be finite with max > min".into(),
            });
        }
        if !(self.ceiling_height.is_finite() && self.ceiling_height > 0.0) {
            return Err(Error::InvalidValue {
                what: format!("scene '{}' ceiling_height", self.name),
                index: "-".into(),
                value: format!("{}", self.ceiling_height),
                reason: "must be finite and > 0".into(),
            });
        }
        for (name, m) in &self.materials {
            m.validate(&format!("material '{name}'"))?;
        }
        for (field, name) in [("floor", &self.floor), ("ceiling", &self.ceiling)] {
            if !self.materials.contains_key(name) {
                return Err(Error::InvalidValue {
                    what: format!("scene '{}' {field}", self.name),
                    index: "-".into(),
                    value: name.clone(),
                    reason: "unknown material".into(),
                });
            }
        }
        for (i, o) in self.objects.iter_mut().enumerate() {
            let what = format!("scene '{}' objects[{i}]", self.name);
            let err = |index: &str, value: String, reason: &str| Error::InvalidValue {
                what: what.clone(),
                index: index.into(),
                value,
                reason: reason.into(),
            };
            if !self.materials.contains_key(&o.material) {
                return Err(err("material", o.material.clone(), "unknown material"));
            }
            if !(o.z[0].is_finite() && o.z[1].is_finite() && o.z[0] >= 0.0 && o.z[0] < o.z[1]) {
                return Err(err("z", format!("{:?}", o.z), "need 0 <= z[0] < z[1]"));
            }
            if o.polygon.len() < 3 {
                return Err(err(
                    "polygon",
                    format!("{} vertices", o.polygon.len()),
                    "need at least 3 vertices",
                ));
            }
            for (k, p) in o.polygon.iter().enumerate() {
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return Err(err(
                        &format!("polygon[{k}]"),
                        format!("{p:?}"),
                        "not finite",
                    ));
                }
                let eps = 1e-9;
                if p[0] < x0 - eps || p[0] > x1 + eps || p[1] < y0 - eps || p[1] > y1 + eps {
                    return Err(err(
                        &format!("polygon[{k}]"),
                        format!("{p:?}"),
                        "outside bounds",
                    ));
                }
            }
            let area = signed_area(&o.vertices());
            if area.abs() < 1e-9 {
                return Err(err("polygon", format!("area {area}"), "degenerate polygon"));
            }
            if area < 0.0 {
                o.polygon.reverse();
            }
            let v = o.vertices();
            let n = v.len();
            for k in 0..n {
                let a = v[k];
                let b = v[(k + 1) % n];
                let c = v[(k + 2) % n];
                if (b - a).cross(c - b) < -1e-12 {
                    return Err(err(
                        &format!("polygon[{}]", (k + 1) % n),
                        format!("{:?}", o.polygon[(k + 1) % n]),
                        "polygon is not convex at this vertex",
                    ));
                }
            }
        }
        Ok(())
    }

    /// True if object `o` blocks the robot body: its bottom is below [`BLOCKING_BELOW`]
    /// and its top above [`STEP_HEIGHT`] (rugs and floor markings do not block).
    pub fn blocks(o: &Object) -> bool {
        o.z[0] < BLOCKING_BELOW && o.z[1] > STEP_HEIGHT
    }

    /// Clearance from `p` to the nearest blocking object (0 if inside one), with its index.
    pub fn clearance(&self, p: Vec2) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        for (i, o) in self.objects.iter().enumerate() {
            if !Scene::blocks(o) {
                continue;
            }
            let d = convex_distance(p, &o.vertices());
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best
    }

    /// Checks that a robot of radius `radius` can stand at `pose`: finite, inside the
    /// bounds, and not inside or within `radius` of a blocking object.
    pub fn check_pose(&self, pose: &Pose2, radius: f64) -> Result<()> {
        let [x0, y0, x1, y1] = self.bounds;
        if !pose.is_finite() || pose.x < x0 || pose.x > x1 || pose.y < y0 || pose.y > y1 {
            return Err(Error::InvalidValue {
                what: format!("pose in scene '{}'", self.name),
                index: "-".into(),
                value: format!("({}, {}, {})", pose.x, pose.y, pose.theta),
                reason: format!("outside the scene bounds {:?}", self.bounds),
            });
        }
        let (d, idx) = self.clearance(pose.position());
        if d < radius {
            let i = idx.unwrap_or(0);
            return Err(Error::InvalidValue {
                what: format!("pose in scene '{}'", self.name),
                index: format!("objects[{i}] ({:?})", self.objects[i].class),
                value: format!("({}, {}, {})", pose.x, pose.y, pose.theta),
                reason: format!(
                    "robot of radius {radius} m collides: clearance {d:.3} m (inside a wall or obstacle)"
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Scene {
        let mut materials = BTreeMap::new();
        materials.insert("m".to_string(), Material::solid([10, 20, 30]));
        Scene {
            name: "tiny".into(),
            bounds: [0.0, 0.0, 4.0, 4.0],
            ceiling_height: 2.5,
            floor: "m".into(),
            ceiling: "m".into(),
            materials,
            objects: vec![Object::aabb(
                SemanticClass::Obstacle,
                "m",
                [1.0, 2.0],
                [1.0, 2.0],
                [0.0, 1.0],
            )],
        }
    }

    #[test]
    fn json_roundtrip_and_orientation() {
        let mut s = tiny();
        s.objects[0].polygon.reverse();
        let text = serde_json::to_string(&s).unwrap();
        let back = Scene::from_json_str(&text, "mem").unwrap();
        assert!(signed_area(&back.objects[0].vertices()) > 0.0);
        let again = Scene::from_json_str(&back.to_json(), "mem").unwrap();
        assert_eq!(back, again);
    }

    #[test]
    fn malformed_scenes_give_typed_errors() {
        let e = Scene::from_json_str("{\"name\": \"x\", ", "bad.json").unwrap_err();
        assert!(matches!(e, Error::Parse { ref source_name, .. } if source_name == "bad.json"));
        let mut s = tiny();
        s.objects[0].material = "nope".into();
        let e = Scene::from_json_str(&s.to_json(), "m").unwrap_err();
        assert!(e.to_string().contains("objects[0]") && e.to_string().contains("nope"));
        let mut s = tiny();
        s.objects[0].polygon = vec![[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.0, 1.0]];
        let e = Scene::from_json_str(&s.to_json(), "m").unwrap_err();
        assert!(e.to_string().contains("convex"), "{e}");
        let mut s = tiny();
        s.objects[0].z = [1.0, 0.5];
        assert!(Scene::from_json_str(&s.to_json(), "m").is_err());
        let mut s = tiny();
        s.objects[0].polygon[1] = [9.0, 1.0];
        assert!(
            Scene::from_json_str(&s.to_json(), "m")
                .unwrap_err()
                .to_string()
                .contains("outside bounds")
        );
    }

    #[test]
    fn poses_inside_obstacles_rejected() {
        let s = tiny();
        assert!(s.check_pose(&Pose2::unwrapped(3.0, 3.0, 0.0), 0.2).is_ok());
        let e = s
            .check_pose(&Pose2::unwrapped(1.5, 1.5, 0.0), 0.2)
            .unwrap_err();
        assert!(e.to_string().contains("objects[0]"));
        assert!(s.check_pose(&Pose2::unwrapped(2.1, 1.5, 0.0), 0.2).is_err());
        assert!(
            s.check_pose(&Pose2::unwrapped(-1.0, 1.5, 0.0), 0.2)
                .is_err()
        );
        assert!(
            s.check_pose(&Pose2::unwrapped(f64::NAN, 1.5, 0.0), 0.2)
                .is_err()
        );
    }
}
