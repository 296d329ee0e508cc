//! Parsers for TUM text files: file lists (`rgb.txt`, `depth.txt`) and trajectories
//! (`groundtruth.txt`), following `associate.py`'s `read_file_list` (commas and tabs
//! count as spaces, `#` lines are comments, lines with fewer than two fields are
//! skipped) but returning typed errors instead of crashing on bad numbers.

use crate::{Error, Result};

/// Timestamped entries of a file list, in file order.
pub type FileList = Vec<(f64, Vec<String>)>;

/// A timestamped pose: `(t, [tx, ty, tz, qx, qy, qz, qw])`.
pub type Trajectory = Vec<(f64, [f64; 7])>;

fn fields(line: &str) -> Vec<String> {
    line.replace([',', '\t'], " ")
        .split(' ')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect()
}

/// Parses a TUM file list. `source` names the file in errors.
pub fn parse_file_list(text: &str, source: &str) -> Result<FileList> {
    let mut out = Vec::new();
    for (no, line) in text.split('\n').enumerate() {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f = fields(line);
        if f.len() < 2 {
            continue;
        }
        let t: f64 = f[0].parse().map_err(|_| Error::Parse {
            source_name: source.into(),
            message: format!("line {}: timestamp '{}' is not a number", no + 1, f[0]),
        })?;
        if !t.is_finite() {
            return Err(Error::Parse {
                source_name: source.into(),
                message: format!("line {}: timestamp '{}' is not finite", no + 1, f[0]),
            });
        }
        out.push((t, f[1..].to_vec()));
    }
    Ok(out)
}

/// Parses a TUM trajectory (`t tx ty tz qx qy qz qw` per line).
pub fn parse_trajectory(text: &str, source: &str) -> Result<Trajectory> {
    let mut out = Vec::new();
    for (t, rest) in parse_file_list(text, source)? {
        let bad = |m: String| Error::Parse {
            source_name: source.into(),
            message: format!("entry at t = {t}: {m}"),
        };
        if rest.len() != 7 {
            return Err(bad(format!(
                "expected 7 values (tx ty tz qx qy qz qw), found {} (truncated line?)",
                rest.len()
            )));
        }
        let mut v = [0.0; 7];
        for (k, s) in rest.iter().enumerate() {
            v[k] = s
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| bad(format!("value {} '{s}' is not a finite number", k + 1)))?;
        }
        out.push((t, v));
    }
    Ok(out)
}

/// Yaw-only unit quaternion `[qx, qy, qz, qw]`.
pub fn quat_from_yaw(theta: f64) -> [f64; 4] {
    let (s, c) = (theta / 2.0).sin_cos();
    [0.0, 0.0, s, c]
}

/// Yaw of a quaternion `[qx, qy, qz, qw]` (rotation about z).
pub fn yaw_from_quat(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_tum_style_lists() {
        let text = "# color images\n# timestamp filename\n1305031102.175304 rgb/1305031102.175304.png\n1305031102.211214\trgb/1305031102.211214.png\n\n12\n";
        let l = parse_file_list(text, "rgb.txt").unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(l[1].0, 1305031102.211214);
        assert_eq!(l[1].1, vec!["rgb/1305031102.211214.png".to_string()]);
        let e = parse_file_list("abc rgb/x.png\n", "rgb.txt").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let g = parse_trajectory("1.0 1 2 3 0 0 0 1\n2.0,1,2,3,0,0,0.6,0.8\n", "gt").unwrap();
        assert_eq!(g[1].1[5], 0.6);
        assert!(
            parse_trajectory("1.0 1 2 3 0 0 0\n", "gt")
                .unwrap_err()
                .to_string()
                .contains("truncated")
        );
        assert!(parse_trajectory("1.0 1 2 3 0 0 x 1\n", "gt").is_err());
        let q = quat_from_yaw(2.5);
        assert!((yaw_from_quat(q) - 2.5).abs() < 1e-12);
    }
}
