//! Define your own generative model, plan with the generic Monte-Carlo evaluator and
//! run it as an agent with the generic particle filter — no other code needed.
//!
//! The model (≈ 50 lines below): a room heated by a radiator. The temperature
//! relaxes toward 12 °C outside, rises by 2 °C per step at full power, and now
//! and then someone opens the door (probability 0.15, −3 °C): a non-Gaussian,
//! two-component transition that no closed form covers. A thermometer reads the
//! temperature with noise σ = 0.5 °C. The agent prefers to read 21 °C.
//!
//! Run: `cargo run --release --example custom_model`

use actinf::planning::policies::all_sequences;
use actinf::prelude::*;
use nalgebra::dvector;
use rand::Rng;
use rand::SeedableRng;
use rand::distr::Distribution;
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;

// ---- the user's model ------------------------------------------------------
struct Room;
const SENSOR_SD: f64 = 0.5;

fn drift(t: f64, power: f64) -> f64 {
    t + 0.1 * (12.0 - t) + 2.0 * power
}

impl GenerativeModel for Room {
    type State = f64;
    type Observation = f64;
    type Action = f64; // heater power in [0, 1]
    type Belief = DiagGaussian; // a moment summary; the planner only samples from it
    type ObservationBelief = DiagGaussian;
    fn prior(&self) -> DiagGaussian {
        DiagGaussian::new(dvector![17.0], dvector![1.0]).expect("valid")
    }
    fn predict(&self, q: &DiagGaussian, u: &f64) -> Result<DiagGaussian> {
        // Moments of the door mixture: mean −0.45, variance 0.2² + 0.15·0.85·9.
        let m = drift(q.mean()[0], *u) - 0.45;
        DiagGaussian::new(dvector![m], dvector![0.81 * q.var()[0] + 0.04 + 1.1475])
    }
    fn predict_observation(&self, q: &DiagGaussian) -> Result<DiagGaussian> {
        DiagGaussian::new(q.mean().clone(), q.var().add_scalar(SENSOR_SD * SENSOR_SD))
    }
}

impl SampleModel for Room {
    fn sample_state<R: Rng + ?Sized>(&self, q: &DiagGaussian, rng: &mut R) -> f64 {
        q.sample(rng)[0]
    }
    fn sample_transition<R: Rng + ?Sized>(&self, t: &f64, u: &f64, rng: &mut R) -> f64 {
        let door = if rng.random::<f64>() < 0.15 {
            -3.0
        } else {
            0.0
        };
        drift(*t, *u) + door + 0.2 * rng.sample::<f64, _>(rand_distr::StandardNormal)
    }
    fn sample_observation<R: Rng + ?Sized>(&self, t: &f64, rng: &mut R) -> f64 {
        Normal::new(*t, SENSOR_SD).expect("valid").sample(rng)
    }
}

impl LikelihoodEntropy for Room {
    fn likelihood_entropy(&self, _: &f64) -> f64 {
        0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * SENSOR_SD * SENSOR_SD).ln()
    }
}

impl LogLikelihood for Room {
    fn ln_likelihood(&self, o: &f64, t: &f64) -> f64 {
        let z = (o - t) / SENSOR_SD;
        -0.5 * (z * z + (2.0 * std::f64::consts::PI * SENSOR_SD * SENSOR_SD).ln())
    }
}

/// The preference: read 21 °C ± 0.5.
struct Comfortable;
impl LogDensity<f64> for Comfortable {
    fn ln_density(&self, o: &f64) -> f64 {
        let z = (o - 21.0) / 0.5;
        -0.5 * (z * z + (2.0 * std::f64::consts::PI * 0.25).ln())
    }
}
// ---- end of the user's model -----------------------------------------------

/// The real room the agent lives in: the same physics, sampled (the agent never sees
/// the temperature, only the thermometer).
struct RealRoom {
    temperature: f64,
    rng: ChaCha8Rng,
}

impl Environment for RealRoom {
    type Observation = f64;
    type Action = f64;
    type Info = f64; // the true temperature, for the printout only
    fn reset(&mut self, seed: u64) -> Result<f64> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.temperature = 16.0;
        Ok(Room.sample_observation(&self.temperature, &mut self.rng))
    }
    fn step(&mut self, power: &f64) -> Result<StepResult<f64, f64>> {
        self.temperature = Room.sample_transition(&self.temperature, power, &mut self.rng);
        Ok(StepResult {
            observation: Room.sample_observation(&self.temperature, &mut self.rng),
            done: false,
            info: self.temperature,
        })
    }
}

/// Perceive (particle filter) → plan (Monte-Carlo EFE) → act, for 12 steps.
fn run_agent() -> Result<()> {
    let plans = all_sequences(&[0.0, 0.5, 1.0], 3)?;
    let planner =
        Planner::new(SampleBased::new(MonteCarloConfig::new(200, 7), Comfortable)).with_gamma(4.0);
    let agent = Agent::new(Room, ParticleInference::new(500, 11), planner, plans, 3);
    let world = RealRoom {
        temperature: 16.0,
        rng: ChaCha8Rng::seed_from_u64(0),
    };
    let mut steps = Recorder::default();
    let mut log = LogObserver {
        out: std::io::stdout(),
    };
    let out = Runner::new(Episode::start(agent, world, 5)?)
        .observe(&mut steps, ObserverMode::Always)
        .observe(&mut log, ObserverMode::Every(4))
        .max_steps(12)
        .run()?;
    println!();
    println!(
        "{:<4} {:>12} {:>14} {:>7}",
        "t", "belief (°C)", "F (nats)", "power"
    );
    for s in &steps.records {
        println!(
            "{:<4} {:>6.2} ± {:<4.2} {:>14.3} {:>7.1}",
            s.t,
            s.belief.mean()[0],
            s.belief.var()[0].sqrt(),
            s.free_energy.total(),
            s.action
        );
    }
    println!(
        "true temperature at the end: {:.2} °C after {} steps",
        out.process.world.temperature, out.steps
    );
    Ok(())
}

fn main() -> Result<()> {
    let model = Room;
    let plans = all_sequences(&[0.0, 0.5, 1.0], 4)?;
    let evaluator = SampleBased::new(MonteCarloConfig::new(400, 42), Comfortable);
    let belief = model.prior();
    let efe = evaluator.evaluate_all(&model, &belief, &plans)?;
    let mut order: Vec<usize> = (0..plans.len()).collect();
    order.sort_by(|a, b| efe[*a].total().total_cmp(&efe[*b].total()));
    println!(
        "Room at 17 °C (sd 1), preferred reading 21 °C; {} plans of 4 heater settings,",
        plans.len()
    );
    println!("each scored from 400 sampled futures (door openings included).");
    println!();
    println!(
        "{:<22} {:>16} {:>10} {:>12}",
        "plan (power per step)", "G ± s.e.", "risk", "ambiguity"
    );
    for &i in order.iter().take(5).chain(order.iter().rev().take(2)) {
        let e = &efe[i];
        let se = e.std_error.expect("Monte-Carlo standard errors");
        println!(
            "{:<22} {:>9.2} ± {:<5.2} {:>10.2} {:>12.2}",
            format!("{:?}", plans[i].actions()),
            e.total(),
            se.total,
            e.risk,
            e.ambiguity
        );
    }
    println!();
    println!(
        "What to notice: the user wrote only the model (sampling, likelihood and its entropy)"
    );
    println!("and a preference; the generic evaluator did the rest, including standard errors.");
    println!(
        "Plans whose G differ by less than ~2 s.e. are not distinguishable at this sample size —"
    );
    println!("raise the sample count to separate them. Ambiguity is the same for every plan here");
    println!("(the thermometer is equally noisy everywhere), so the ranking is all risk.");
    println!();
    println!("Now the same model as an agent in a room that starts at 16 °C: each step the");
    println!("particle filter turns the reading into a belief (F ≈ −ln p(reading)), the planner");
    println!(
        "scores 27 three-step plans and the first heater setting of the chosen one is applied."
    );
    run_agent()?;
    println!();
    println!("What to notice: the belief follows the thermometer within half a degree; the heater");
    println!("runs at full power while the room is cold and eases off near 21 °C; and F jumps");
    println!("(surprise) on the steps where the door opened and the reading fell 3 °C below the");
    println!("prediction, after which the agent heats again.");
    Ok(())
}
