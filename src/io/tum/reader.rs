//! Reader of TUM RGB-D sequences (any sequence from the TUM benchmark, or ours).

use super::DEPTH_SCALE;
use super::associate::associate;
use super::list::{FileList, Trajectory, parse_file_list, parse_trajectory};
use crate::io::fsio::read_string;
use crate::io::image::{ImageData, read_png};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// An opened sequence: the parsed lists and the associated (rgb, depth) frames.
#[derive(Clone, Debug)]
pub struct TumSequence {
    root: PathBuf,
    /// Entries of `rgb.txt`.
    pub rgb: FileList,
    /// Entries of `depth.txt`.
    pub depth: FileList,
    /// `groundtruth.txt` if present.
    pub groundtruth: Option<Trajectory>,
    /// `odometry.txt` if present.
    pub odometry: Option<Trajectory>,
    /// `semantic.txt` if present.
    pub semantic: Option<FileList>,
    /// `actions.txt` if present (timestamp, fields).
    pub actions: Option<FileList>,
    /// `camera.txt` if present: pinhole `[fx, fy, cx, cy, width, height]` (written by
    /// actinf; TUM's own sequences document their calibration separately).
    pub camera: Option<[f64; 6]>,
    /// Associated `(rgb index, depth index)` pairs.
    pub pairs: Vec<(usize, usize)>,
}

/// One loaded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TumFrame {
    /// RGB timestamp.
    pub t: f64,
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Interleaved RGB.
    pub rgb: Vec<u8>,
    /// Depth in metres (0 = no measurement).
    pub depth: Vec<f32>,
}

fn optional(path: &Path) -> Result<Option<String>> {
    if path.exists() {
        read_string(path).map(Some)
    } else {
        Ok(None)
    }
}

/// Parses `camera.txt`: one line `fx fy cx cy width height` after `#` comments.
fn parse_camera(text: &str, source: &str) -> Result<[f64; 6]> {
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    let v: Vec<f64> = line
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    match v.as_slice() {
        &[fx, fy, cx, cy, w, h]
            if fx > 0.0 && fy > 0.0 && w >= 1.0 && h >= 1.0 && v.iter().all(|x| x.is_finite()) =>
        {
            Ok([fx, fy, cx, cy, w, h])
        }
        _ => Err(Error::Parse {
            source_name: source.into(),
            message: format!("expected `fx fy cx cy width height` (fx, fy > 0), found {line:?}"),
        }),
    }
}

impl TumSequence {
    /// Opens a sequence directory; `rgb.txt` and `depth.txt` are required, the rest
    /// optional. RGB and depth are associated with `max_difference` seconds (0.02 in TUM).
    pub fn open(dir: impl AsRef<Path>, max_difference: f64) -> Result<Self> {
        let root = dir.as_ref().to_path_buf();
        let list = |name: &str| -> Result<FileList> {
            let p = root.join(name);
            parse_file_list(&read_string(&p)?, &p.display().to_string())
        };
        let rgb = list("rgb.txt")?;
        let depth = list("depth.txt")?;
        let traj = |name: &str| -> Result<Option<Trajectory>> {
            let p = root.join(name);
            optional(&p)?
                .map(|t| parse_trajectory(&t, &p.display().to_string()))
                .transpose()
        };
        let groundtruth = traj("groundtruth.txt")?;
        let odometry = traj("odometry.txt")?;
        let opt_list = |name: &str| -> Result<Option<FileList>> {
            let p = root.join(name);
            optional(&p)?
                .map(|t| parse_file_list(&t, &p.display().to_string()))
                .transpose()
        };
        let semantic = opt_list("semantic.txt")?;
        let actions = opt_list("actions.txt")?;
        let ta: Vec<f64> = rgb.iter().map(|e| e.0).collect();
        let tb: Vec<f64> = depth.iter().map(|e| e.0).collect();
        let pairs = associate(&ta, &tb, 0.0, max_difference);
        let camera_path = root.join("camera.txt");
        let camera = optional(&camera_path)?
            .map(|t| parse_camera(&t, &camera_path.display().to_string()))
            .transpose()?;
        Ok(Self {
            root,
            rgb,
            depth,
            groundtruth,
            odometry,
            semantic,
            actions,
            camera,
            pairs,
        })
    }

    /// The sequence directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Number of associated frames.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True if no frames were associated.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    fn file(&self, list: &FileList, i: usize, what: &str) -> Result<PathBuf> {
        let e = &list[i];
        let name = e.1.first().ok_or_else(|| Error::Parse {
            source_name: format!("{}/{what}", self.root.display()),
            message: format!("entry at t = {} has no file name", e.0),
        })?;
        Ok(self.root.join(name))
    }

    /// Loads associated frame `k` (RGB converted to 8-bit RGB, depth to metres).
    pub fn frame(&self, k: usize) -> Result<TumFrame> {
        let &(i, j) = self.pairs.get(k).ok_or_else(|| Error::OutOfRange {
            what: "TUM frame".into(),
            index: k,
            bound: self.pairs.len(),
        })?;
        let rp = self.file(&self.rgb, i, "rgb.txt")?;
        let dp = self.file(&self.depth, j, "depth.txt")?;
        let ri = read_png(&rp)?;
        let di = read_png(&dp)?;
        if (ri.width, ri.height) != (di.width, di.height) {
            return Err(Error::Shape {
                what: format!("{} vs {}", rp.display(), dp.display()),
                expected: format!("{} x {}", ri.width, ri.height),
                found: format!("{} x {}", di.width, di.height),
            });
        }
        let rgb = match ri.data {
            ImageData::Rgb8(v) => v,
            ImageData::Gray8(v) => v.iter().flat_map(|&g| [g, g, g]).collect(),
            ImageData::Gray16(v) => v.iter().flat_map(|&g| [(g >> 8) as u8; 3]).collect(),
        };
        let depth = match di.data {
            ImageData::Gray16(v) => v.iter().map(|&d| (d as f64 / DEPTH_SCALE) as f32).collect(),
            _ => {
                return Err(Error::Parse {
                    source_name: dp.display().to_string(),
                    message: "depth image must be 16-bit greyscale".into(),
                });
            }
        };
        Ok(TumFrame {
            t: self.rgb[i].0,
            width: ri.width,
            height: ri.height,
            rgb,
            depth,
        })
    }

    /// Semantic labels of associated frame `k`, if the sequence has them (associated to
    /// the RGB timestamp within `max_difference`).
    pub fn semantic(&self, k: usize, max_difference: f64) -> Result<Option<Vec<u8>>> {
        let Some(sem) = &self.semantic else {
            return Ok(None);
        };
        let &(i, _) = self.pairs.get(k).ok_or_else(|| Error::OutOfRange {
            what: "TUM frame".into(),
            index: k,
            bound: self.pairs.len(),
        })?;
        let t = self.rgb[i].0;
        let ts: Vec<f64> = sem.iter().map(|e| e.0).collect();
        let m = associate(&[t], &ts, 0.0, max_difference);
        let Some(&(_, j)) = m.first() else {
            return Ok(None);
        };
        let p = self.file(sem, j, "semantic.txt")?;
        match read_png(&p)?.data {
            ImageData::Gray8(v) => Ok(Some(v)),
            _ => Err(Error::Parse {
                source_name: p.display().to_string(),
                message: "semantic image must be 8-bit greyscale".into(),
            }),
        }
    }

    /// Ground-truth pose associated with frame `k`'s RGB timestamp, if any.
    pub fn groundtruth_at(&self, k: usize, max_difference: f64) -> Option<[f64; 7]> {
        let gt = self.groundtruth.as_ref()?;
        let &(i, _) = self.pairs.get(k)?;
        let ts: Vec<f64> = gt.iter().map(|e| e.0).collect();
        associate(&[self.rgb[i].0], &ts, 0.0, max_difference)
            .first()
            .map(|&(_, j)| gt[j].1)
    }
}
