//! Pre-trained deep state-space models shipped with the crate (embedded with
//! `include_bytes!`, no file path needed at run time).
//!
//! [`warehouse`] is trained on teleop-like routes through the warehouse scene
//! (`world::scenes::warehouse`, camera 64×48 px, hfov 90°, height 0.88 m; one model step =
//! 0.2 s, actions = the commanded twist `(v [m/s], ω [rad/s])`). Its networks keep Table 1's
//! architecture (eight 3×3 convolutions, strides 2/1 alternating, LeakyReLU; a linear
//! posterior layer; an LSTM prior; a mirrored nearest-neighbour-upsampling likelihood;
//! `d = 32`) at reduced widths — filters 16, 16, 32, 32, 64, 64, 64, 64, posterior layer 256,
//! LSTM 128 — so that the file stays under 4 MB (Table 1's widths at 80×64 are ~6 M
//! parameters, 24 MB) and one posterior step plus one G_low evaluation (eq. 12, N = 10 × 3
//! policies × H = 10) fit a 2-core perception-action budget. The exact reproducing commands
//! (`actinf world record …`, `actinf train ssm …`) are in README.md ("Shipped model") and
//! papers/003 (deviations from Table 1).
//!
//! ```
//! use actinf::generative::neural::ssm::{shipped, SsmImage};
//! let m = shipped::warehouse()?;
//! let c = m.config();
//! let grey = SsmImage::new(3, c.height, c.width, vec![0.5; c.pixels()])?;
//! let b = m.filter_posterior(None, &[0.0, 0.0], &grey)?;
//! assert!(b.mean.iter().all(|v| v.is_finite()));
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{DeepSsm, SsmConfig};
use crate::Result;

/// The bytes of `models/warehouse_ssm.safetensors` (a [`super::bundle`] file).
pub const WAREHOUSE_BYTES: &[u8] = include_bytes!("../../../../models/warehouse_ssm.safetensors");

/// Camera the warehouse model was trained with: `(width, height, hfov [deg], height [m])`.
pub const WAREHOUSE_CAMERA: (usize, usize, f64, f64) = (64, 48, 90.0, 0.88);

/// Seconds of simulated time per model step of the warehouse model (frames recorded at
/// `--dt 0.2`, trained with frame skip 1).
pub const WAREHOUSE_STEP_S: f64 = 0.2;

/// The configuration of the shipped warehouse model.
pub fn warehouse_config() -> SsmConfig {
    SsmConfig {
        height: 48,
        width: 64,
        filters: vec![16, 16, 32, 32, 64, 64, 64, 64],
        strides: vec![2, 1, 2, 1, 2, 1, 2, 1],
        hidden: 256,
        lstm: 128,
        ..SsmConfig::default()
    }
}

/// Loads the shipped warehouse model.
///
/// # Errors
/// Only if the embedded bytes were corrupted at build time ([`DeepSsm::from_bytes`]).
pub fn warehouse() -> Result<DeepSsm> {
    DeepSsm::from_bytes_named(
        WAREHOUSE_BYTES,
        Some(&warehouse_config()),
        "models/warehouse_ssm.safetensors (embedded)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::neural::ssm::SsmImage;
    use crate::geometry::Pose2;
    use crate::inference::ssm::places::cosine_distance;
    use crate::world::render::Renderer;
    use crate::world::{CameraConfig, scenes};

    fn view(r: &Renderer, p: Pose2) -> SsmImage {
        let f = r.render(&p);
        SsmImage::from_rgb8(f.width, f.height, &f.rgb).unwrap()
    }

    #[test]
    fn shipped_warehouse_model_filters_rendered_frames() {
        let m = warehouse().unwrap();
        assert!(
            WAREHOUSE_BYTES.len() <= 4 << 20,
            "{} bytes",
            WAREHOUSE_BYTES.len()
        );
        let (w, h, hfov, ch) = WAREHOUSE_CAMERA;
        let cam = CameraConfig {
            width: w,
            height: h,
            hfov_deg: hfov,
            height_m: ch,
        };
        let r = Renderer::new(&scenes::warehouse(), cam).unwrap();
        // Drive 10 steps along the first aisle (0.25 m/s for 0.2 s each).
        let mut b = None;
        for k in 0..10 {
            let p = Pose2::new(2.0 + 0.05 * k as f64, 1.6, 0.0);
            let a = if k == 0 { [0.0, 0.0] } else { [0.25, 0.0] };
            let (nb, fe) = m.filter(b.as_ref(), &a, &view(&r, p)).unwrap();
            assert!(fe.total().is_finite());
            assert!(nb.mean.iter().chain(&nb.log_var).all(|v| v.is_finite()));
            b = Some(nb);
        }
        // A trained model reconstructs a view far better than the mean grey image
        // would (pixel MSE of the decoded posterior mean).
        let img = view(&r, Pose2::new(2.5, 1.6, 0.0));
        let q = m.filter_posterior(None, &[0.0, 0.0], &img).unwrap();
        let rec = m
            .decode_states(std::slice::from_ref(&q.mean))
            .unwrap()
            .remove(0);
        let mse = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| ((x - y) as f64).powi(2))
                .sum::<f64>()
                / a.len() as f64
        };
        let mean = img.data().iter().map(|&v| v as f64).sum::<f64>() / img.data().len() as f64;
        let grey = vec![mean as f32; img.data().len()];
        assert!(mse(rec.data(), img.data()) < 0.5 * mse(&grey, img.data()));
        // The same view seen twice maps to the same state; a view from the opposite end of
        // the hall, facing the other way, does not.
        let same = m.filter_posterior(None, &[0.0, 0.0], &img).unwrap();
        let other = view(&r, Pose2::new(16.0, 11.6, std::f64::consts::PI));
        let far = m.filter_posterior(None, &[0.0, 0.0], &other).unwrap();
        assert!(cosine_distance(&q.mean, &same.mean) < 1e-6);
        assert!(cosine_distance(&q.mean, &far.mean) > 0.05);
    }
}
