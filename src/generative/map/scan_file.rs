//! A plain text file of labelled point-cloud scans, the exchange format between our octree
//! and the OctoMap reference tool (`scripts/octomap/octomap_reference.cpp`).
//!
//! ```text
//! # comments
//! resolution 0.05
//! max_range 4
//! scans 2
//! scan origin X Y Z points N
//! x y z label          (N lines; f32 in shortest round-trip form, label 0–255)
//! ```

use super::backproject::PointCloud;
use crate::io::fsio::{atomic_write, read_string};
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Scans with the octree settings they are meant for.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanFile {
    /// Octree resolution (m).
    pub resolution: f64,
    /// Maximum range (m); negative: unlimited.
    pub max_range: f64,
    /// The scans, in insertion order (labels present on every point).
    pub scans: Vec<PointCloud>,
}

impl ScanFile {
    /// The file's text.
    pub fn to_text(&self) -> String {
        let mut s = String::from("# actinf labelled scans: x y z label per point\n");
        let _ = writeln!(
            s,
            "resolution {}\nmax_range {}\nscans {}",
            self.resolution,
            self.max_range,
            self.scans.len()
        );
        for c in &self.scans {
            let o = c.origin;
            let _ = writeln!(
                s,
                "scan origin {} {} {} points {}",
                o[0],
                o[1],
                o[2],
                c.points.len()
            );
            for (i, p) in c.points.iter().enumerate() {
                let l = c.labels.as_ref().map_or(0, |l| l[i]);
                let _ = writeln!(s, "{} {} {} {l}", p[0], p[1], p[2]);
            }
        }
        s
    }

    /// Writes the file atomically.
    ///
    /// # Errors
    /// I/O failure.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        atomic_write(path, self.to_text().as_bytes())
    }

    /// Reads a file.
    ///
    /// # Errors
    /// I/O failure or a malformed line (named by number).
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let p = path.as_ref();
        Self::parse(&read_string(p)?, &p.display().to_string())
    }

    /// Parses the text.
    ///
    /// # Errors
    /// A malformed or missing line, a point count that disagrees with the header, a NaN or
    /// infinite origin or point.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let err = |line: usize, m: String| Error::Parse {
            source_name: source.into(),
            message: format!("line {line}: {m}"),
        };
        let mut field = |name: &str| -> Result<(usize, f64)> {
            let (n, l) = lines
                .next()
                .ok_or_else(|| err(0, format!("missing `{name}` line")))?;
            let v = l
                .strip_prefix(name)
                .and_then(|r| r.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(n, format!("expected `{name} <number>`, found {l:?}")))?;
            Ok((n, v))
        };
        let (n, resolution) = field("resolution")?;
        if resolution <= 0.0 {
            return Err(err(n, format!("resolution {resolution} must be > 0")));
        }
        let (_, max_range) = field("max_range")?;
        let (n, count) = field("scans")?;
        if count < 0.0 || count.fract() != 0.0 {
            return Err(err(n, format!("scan count {count} is not a whole number")));
        }
        // Counts come from the file: reserve at most a little, so that a corrupt count is a
        // parse error (too few lines), not a failed allocation.
        const RESERVE: usize = 1 << 12;
        let mut scans = Vec::with_capacity((count as usize).min(RESERVE));
        for _ in 0..count as usize {
            let (n, l) = lines
                .next()
                .ok_or_else(|| err(0, "fewer scans than announced".into()))?;
            let w: Vec<&str> = l.split_whitespace().collect();
            let ok = w.len() == 7 && w[0] == "scan" && w[1] == "origin" && w[5] == "points";
            let origin: Vec<f32> = w
                .get(2..5)
                .unwrap_or(&[])
                .iter()
                .filter_map(|v| v.parse().ok())
                .collect();
            let points: Option<usize> = w.get(6).and_then(|v| v.parse().ok());
            let (true, 3, Some(np)) = (ok, origin.len(), points) else {
                return Err(err(
                    n,
                    format!("expected `scan origin X Y Z points N`, found {l:?}"),
                ));
            };
            if origin.iter().any(|v| !v.is_finite()) {
                return Err(err(n, format!("non-finite scan origin {l:?}")));
            }
            let mut cloud = PointCloud {
                origin: [origin[0], origin[1], origin[2]],
                points: Vec::with_capacity(np.min(RESERVE)),
                labels: Some(Vec::with_capacity(np.min(RESERVE))),
            };
            for _ in 0..np {
                let (n, l) = lines
                    .next()
                    .ok_or_else(|| err(0, "fewer points than announced".into()))?;
                let w: Vec<&str> = l.split_whitespace().collect();
                let xyz: Vec<f32> = w.iter().take(3).filter_map(|v| v.parse().ok()).collect();
                let label = w.get(3).and_then(|v| v.parse::<u8>().ok());
                let (4, 3, Some(label)) = (w.len(), xyz.len(), label) else {
                    return Err(err(n, format!("expected `x y z label`, found {l:?}")));
                };
                if xyz.iter().any(|v| !v.is_finite()) {
                    return Err(err(n, format!("non-finite point {l:?}")));
                }
                cloud.points.push([xyz[0], xyz[1], xyz[2]]);
                cloud.labels.as_mut().expect("labels").push(label);
            }
            scans.push(cloud);
        }
        if let Some((n, l)) = lines.next() {
            return Err(err(
                n,
                format!("unexpected line after the last scan: {l:?}"),
            ));
        }
        Ok(Self {
            resolution,
            max_range,
            scans,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_truncation() {
        let f = ScanFile {
            resolution: 0.1,
            max_range: -1.0,
            scans: vec![PointCloud {
                origin: [0.1, -0.2, 0.3],
                points: vec![[1.0e-3, 2.5, -7.25], [0.1, 0.2, 0.3]],
                labels: Some(vec![3, 255]),
            }],
        };
        let t = f.to_text();
        assert_eq!(ScanFile::parse(&t, "t").unwrap(), f);
        let cut = &t[..t.len() - 10];
        assert!(matches!(
            ScanFile::parse(cut, "t"),
            Err(Error::Parse { .. })
        ));
        assert!(ScanFile::parse(&t.replace("2.5", "NaN"), "t").is_err());
    }
}
