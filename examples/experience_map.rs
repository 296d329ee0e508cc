//! Build an experience map from a simulated drive with noisy odometry.
//!
//! A robot drives `--laps` laps of a square (or a figure-8) at 5 Hz. Its
//! odometry is biased and noisy. Each frame it:
//!
//! 1. presents its latent state to the view memory, which may inject energy
//!    at the pose cell where that state was first seen;
//! 2. updates the pose cells with the odometry (path integration + attractor);
//! 3. feeds (latent state, decoded pose) and the odometric motion to the
//!    experience map, which creates nodes, closes loops and relaxes.
//!
//! **Stand-in latent states.** The learned deep state-space model is not part
//! of this example; its 32-d states are replaced by a smooth function of the
//! TRUE pose (random Fourier features of position and heading) plus Gaussian
//! noise. This is a synthetic stand-in, not a learned representation.
//!
//! It prints drift before and after relaxation and the cost of a pose-cell
//! update, and writes an SVG of the true path, the raw odometry and the
//! relaxed map.
//!
//! ```text
//! cargo run --release --no-default-features --example experience_map -- \
//!     [--path square|figure8] [--laps 3] [--seed 1] [--out target/experience_map.svg]
//! ```

use actinf::Result;
use actinf::generative::location::{
    ExperienceConfig, ExperienceMap, LocationModel, StatePose, align_similarity,
};
use actinf::generative::pose::{PoseCellConfig, PoseCells, ViewConfig, ViewMemory};
use actinf::geometry::{Pose2, Twist};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::{FRAC_PI_2, TAU};
use std::fmt::Write as _;
use std::time::Instant;

const DT: f64 = 0.2;

struct Args {
    path: String,
    laps: usize,
    seed: u64,
    out: String,
}

fn args() -> Args {
    let mut a = Args {
        path: "square".into(),
        laps: 3,
        seed: 1,
        out: "target/experience_map.svg".into(),
    };
    let v: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i + 1 < v.len() {
        match v[i].as_str() {
            "--path" => a.path = v[i + 1].clone(),
            "--laps" => a.laps = v[i + 1].parse().unwrap_or(a.laps),
            "--seed" => a.seed = v[i + 1].parse().unwrap_or(a.seed),
            "--out" => a.out = v[i + 1].clone(),
            other => eprintln!("ignoring argument {other}"),
        }
        i += 2;
    }
    a
}

/// Commanded twists for one lap.
fn lap(path: &str) -> Vec<Twist> {
    let mut out = Vec::new();
    let v = 0.5;
    match path {
        "figure8" => {
            let r = 2.5;
            let n = (TAU * r / v / DT).round() as usize;
            out.extend(std::iter::repeat_n(Twist::new(v, v / r), n));
            out.extend(std::iter::repeat_n(Twist::new(v, -v / r), n));
        }
        _ => {
            let side = 8.0;
            for _ in 0..4 {
                out.extend(std::iter::repeat_n(
                    Twist::new(v, 0.0),
                    (side / v / DT) as usize,
                ));
                // turn in place by 90° over 2 s
                out.extend(std::iter::repeat_n(Twist::new(0.0, FRAC_PI_2 / 2.0), 10));
            }
        }
    }
    out
}

/// STAND-IN for the learned model's latent state: random Fourier features of
/// the true pose, plus noise.
struct SyntheticStates {
    w: Vec<[f64; 4]>,
    phase: Vec<f64>,
    noise: Normal<f64>,
}

impl SyntheticStates {
    fn new(dim: usize, rng: &mut impl Rng) -> Self {
        let n = Normal::new(0.0, 1.0).unwrap();
        let (lxy, lth) = (2.0, 1.0);
        let w = (0..dim)
            .map(|_| {
                [
                    n.sample(rng) / lxy,
                    n.sample(rng) / lxy,
                    n.sample(rng) / lth,
                    n.sample(rng) / lth,
                ]
            })
            .collect();
        let phase = (0..dim).map(|_| rng.random::<f64>() * TAU).collect();
        Self {
            w,
            phase,
            noise: Normal::new(0.0, 0.02).unwrap(),
        }
    }

    fn state(&self, p: &Pose2, rng: &mut impl Rng) -> Vec<f64> {
        let (s, c) = p.theta.sin_cos();
        self.w
            .iter()
            .zip(&self.phase)
            .map(|(w, ph)| {
                (w[0] * p.x + w[1] * p.y + w[2] * c + w[3] * s + ph).cos() + self.noise.sample(rng)
            })
            .collect()
    }
}

fn main() -> Result<()> {
    let a = args();
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let states = SyntheticStates::new(32, &mut rng);
    let pc_cfg = PoseCellConfig {
        cell_size: 0.25,
        ..PoseCellConfig::default()
    };
    let mut pc = PoseCells::new(pc_cfg.clone())?;
    let mut views = ViewMemory::new(ViewConfig::default())?;
    let mut map = ExperienceMap::new(ExperienceConfig::default())?;
    // odometry error: 3 % scale, 0.01 rad/s gyro bias, white noise
    let (scale, bias) = (1.03, 0.01);
    let nv = Normal::new(0.0, 0.02).unwrap();
    let nw = Normal::new(0.0, 0.02).unwrap();

    let commands: Vec<Twist> = (0..a.laps).flat_map(|_| lap(&a.path)).collect();
    let mut truth = Pose2::default();
    let mut dead = Pose2::default();
    let (mut true_path, mut odo_path) = (vec![[0.0, 0.0]], vec![[0.0, 0.0]]);
    let mut node_truth: Vec<[f64; 2]> = Vec::new();
    let mut node_raw: Vec<[f64; 2]> = Vec::new();
    let (mut pc_time, mut map_time) = (Vec::new(), Vec::new());
    let (mut closures, mut wrong) = (0usize, 0usize);
    let mut box_cells = 0usize;
    for (t, cmd) in commands.iter().enumerate() {
        truth = truth.integrate(cmd, DT);
        let odo = Twist::new(
            cmd.linear * scale + nv.sample(&mut rng),
            cmd.angular + bias + nw.sample(&mut rng),
        );
        dead = dead.integrate(&odo, DT);
        true_path.push([truth.x, truth.y]);
        odo_path.push([dead.x, dead.y]);
        let s = states.state(&truth, &mut rng);
        let vm = views.observe(&s, pc.cell_pose())?;
        let inj: Vec<_> = vm.injection.into_iter().collect();
        let t0 = Instant::now();
        let step = pc.step(&odo, DT, &inj)?;
        pc_time.push(t0.elapsed().as_secs_f64());
        box_cells += step.box_cells;
        let t1 = Instant::now();
        let u = map.learn(
            &StatePose {
                state: s,
                pose: step.cell_pose,
            },
            &Pose2::from_twist(&odo, DT),
        )?;
        map_time.push(t1.elapsed().as_secs_f64());
        if u.created {
            node_truth.push([truth.x, truth.y]);
            let p = map.node(u.location)?.map_pose;
            node_raw.push([p.x, p.y]);
        }
        if u.loop_closure {
            closures += 1;
            let d = {
                let q = node_truth[u.location];
                (q[0] - truth.x).hypot(q[1] - truth.y)
            };
            if d > 1.0 {
                wrong += 1;
            }
        }
        if t == 0 {
            // warm-up excluded from timing
            pc_time.clear();
        }
    }
    let relaxed: Vec<[f64; 2]> = (0..map.len())
        .map(|k| {
            let p = map.node(k).unwrap().map_pose;
            [p.x, p.y]
        })
        .collect();
    let odo_fit = align_similarity(&odo_path, &true_path, false)?;
    let raw_fit = align_similarity(&node_raw, &node_truth, false)?;
    let relaxed_fit = align_similarity(&relaxed, &node_truth, false)?;
    let end_err = (dead.x - truth.x).hypot(dead.y - truth.y);

    // Reference cost: the full-grid update on a copy of the final state.
    let mut reference = pc.clone();
    let mut ref_time = Vec::new();
    for cmd in commands.iter().take(10) {
        let t0 = Instant::now();
        reference.step_reference(cmd, DT, &[])?;
        ref_time.push(t0.elapsed().as_secs_f64());
    }
    let mut fast = pc.clone();
    let mut fast_time = Vec::new();
    for cmd in commands.iter().take(10) {
        let t0 = Instant::now();
        fast.step(cmd, DT, &[])?;
        fast_time.push(t0.elapsed().as_secs_f64());
    }

    let map_max = map_time.iter().copied().fold(0.0, f64::max) * 1e3;

    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e3
    };
    println!(
        "path {} × {} laps, {} frames at {} Hz, seed {}",
        a.path,
        a.laps,
        commands.len(),
        1.0 / DT,
        a.seed
    );
    println!("  (latent states: synthetic stand-in — smooth function of the true pose + noise)");
    println!();
    println!("| quantity | value |");
    println!("|---|---|");
    println!("| raw odometry: end-point error | {end_err:.2} m |");
    println!(
        "| raw odometry: RMS error over the path (rigid fit) | {:.2} m |",
        odo_fit.rms
    );
    println!(
        "| map nodes / links | {} / {} |",
        map.len(),
        map.link_count()
    );
    println!("| loop closures (wrong: > 1 m apart) | {closures} ({wrong}) |");
    println!(
        "| node RMS error before relaxation (raw odometry, rigid fit) | {:.2} m |",
        raw_fit.rms
    );
    println!(
        "| node RMS error after relaxation (rigid fit) | {:.2} m |",
        relaxed_fit.rms
    );
    println!(
        "| map memory | {} B ({:.0} B/node) |",
        map.memory_bytes(),
        map.memory_per_node()
    );
    println!("| view templates | {} |", views.views().len());
    println!(
        "| pose-cell update, median over the run | {:.3} ms (mean box {} cells) |",
        med(&mut pc_time),
        box_cells / commands.len()
    );
    println!(
        "| pose-cell update vs full-grid reference (10 frames, same state) | {:.3} ms vs {:.1} ms (×{:.0}) |",
        med(&mut fast_time),
        med(&mut ref_time),
        med(&mut ref_time) / med(&mut fast_time)
    );
    println!(
        "| experience-map learn + relax, median / max | {:.3} / {:.3} ms |",
        med(&mut map_time),
        map_max
    );

    write_svg(&a.out, &true_path, &odo_path, &odo_fit, &map, &relaxed_fit)?;
    println!();
    println!("wrote {}", a.out);
    Ok(())
}

fn write_svg(
    out: &str,
    truth: &[[f64; 2]],
    odo: &[[f64; 2]],
    odo_fit: &actinf::generative::location::Similarity2,
    map: &ExperienceMap,
    map_fit: &actinf::generative::location::Similarity2,
) -> Result<()> {
    let odo: Vec<[f64; 2]> = odo.iter().map(|p| odo_fit.apply(*p)).collect();
    let nodes: Vec<[f64; 2]> = (0..map.len())
        .map(|k| {
            let p = map.node(k).unwrap().map_pose;
            map_fit.apply([p.x, p.y])
        })
        .collect();
    let all = truth.iter().chain(&odo).chain(&nodes);
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in all {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let (w, pad) = (600.0, 1.0);
    let s = w / ((x1 - x0).max(y1 - y0) + 2.0 * pad);
    let tx = |p: &[f64; 2]| ((p[0] - x0 + pad) * s, (y1 - p[1] + pad) * s);
    let poly = |pts: &[[f64; 2]], colour: &str, width: f64| {
        let mut d = String::new();
        for p in pts {
            let (x, y) = tx(p);
            let _ = write!(d, "{x:.1},{y:.1} ");
        }
        format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"{width}\" points=\"{d}\"/>\n"
        )
    };
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{w:.0}\" viewBox=\"0 0 {w:.0} {w:.0}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    svg += &poly(truth, "#2a2", 2.0);
    svg += &poly(&odo, "#d33", 1.0);
    for e in map.graph().raw_edges() {
        let (a, b) = (
            tx(&nodes[e.source().index()]),
            tx(&nodes[e.target().index()]),
        );
        let _ = writeln!(
            svg,
            "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#36c\" stroke-width=\"1\"/>",
            a.0, a.1, b.0, b.1
        );
    }
    for n in &nodes {
        let (x, y) = tx(n);
        let _ = writeln!(
            svg,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2\" fill=\"#36c\"/>"
        );
    }
    let _ = write!(
        svg,
        "<text x=\"10\" y=\"20\" font-family=\"sans-serif\" font-size=\"13\"><tspan fill=\"#2a2\">true path</tspan> · <tspan fill=\"#d33\">raw odometry</tspan> · <tspan fill=\"#36c\">relaxed experience map</tspan> (rigid fit to truth; latent states are a synthetic stand-in)</text>\n</svg>\n"
    );
    let tmp = format!("{out}.tmp");
    std::fs::write(&tmp, svg).map_err(|e| actinf::Error::io(&tmp, e))?;
    std::fs::rename(&tmp, out).map_err(|e| actinf::Error::io(out, e))?;
    Ok(())
}
