//! Quick render timing (frames/s) for the built-in scenes at 64 x 80:
//! `cargo run --release --example render_timing`.
use actinf::geometry::Pose2;
use actinf::world::{CameraConfig, Frame, OccupancyGrid, Renderer, scenes};
use rand::{Rng, SeedableRng};

/// CPU time of this process (user + system) in seconds, from /proc (Linux), so the
/// figure does not depend on other load on the machine.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    for name in ["room", "warehouse", "apartment-train-0"] {
        let scene = scenes::by_name(name).unwrap();
        let g = OccupancyGrid::from_scene(&scene, 0.05, 0.18).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut poses = Vec::new();
        while poses.len() < 256 {
            let i = rng.random_range(0..g.occupied.len());
            if !g.occupied[i] {
                let p = g.center(i / g.cols, i % g.cols);
                poses.push(Pose2::new(
                    p.x,
                    p.y,
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                ));
            }
        }
        let r = Renderer::new(&scene, CameraConfig::default()).unwrap();
        let mut f = Frame::new(80, 64);
        let n = 20000;
        let c0 = cpu_seconds();
        let t0 = std::time::Instant::now();
        for k in 0..n {
            r.render_into(&poses[k % poses.len()], &mut f);
        }
        let dt = t0.elapsed().as_secs_f64();
        let cpu = c0
            .zip(cpu_seconds())
            .map(|(a, b)| b - a)
            .unwrap_or(f64::NAN);
        println!(
            "{name:>20}: {:.0} frames/s wall ({:.1} us/frame), {:.0} frames per CPU-second",
            n as f64 / dt,
            dt / n as f64 * 1e6,
            n as f64 / cpu
        );
    }
}
