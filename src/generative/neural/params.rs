//! Reproducible parameter creation: a [`VarMap`]-backed `VarBuilder` whose initial values come
//! from our own seeded RNG instead of candle's CPU `rand`/`randn` (which ignore seeds).
//!
//! Each variable is drawn from a ChaCha8 stream seeded by `(seed, FNV-1a(name))`, so its
//! initial value depends only on the seed and its full path, not on construction order.
//! candle's initialisers are reproduced: `Const`, `Uniform`, `Randn`, and `Kaiming`
//! (std `gain/√fan`, uniform bound `√3·std`; He et al. 2015).
//!
//! **Buffers.** State that is saved with a model but not trained — batch normalisation's
//! running statistics — lives in the store as ordinary variables whose last path segment is
//! one of [`BUFFER_NAMES`] (PyTorch's state-dict names). Bundles and checkpoints therefore
//! save and load buffers with the parameters, unchanged. The layers only read them detached
//! and update them with `Var::set`, so they never get a gradient, and AdamW, which leaves a
//! variable without a gradient untouched, never moves them. [`ParamStore::trainable_vars`] and
//! [`ParamStore::buffers`] split the two.
//!
//! ```
//! use actinf::generative::neural::params::ParamStore;
//! use candle_core::DType;
//! let a = ParamStore::new(7);
//! let b = ParamStore::new(7);
//! let wa = candle_nn::linear(3, 2, a.var_builder(DType::F32).pp("fc"))?;
//! let wb = candle_nn::linear(3, 2, b.var_builder(DType::F32).pp("fc"))?;
//! assert_eq!(wa.weight().to_vec2::<f32>()?, wb.weight().to_vec2::<f32>()?);
//! # Ok::<(), candle_core::Error>(())
//! ```

use candle_core::{DType, Device, Shape, Tensor, Var};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Last path segments that mark a variable as a buffer (module docs).
pub const BUFFER_NAMES: [&str; 2] = ["running_mean", "running_var"];

/// Whether the variable `name` is a buffer: its last `.`-separated segment is one of
/// [`BUFFER_NAMES`].
pub fn is_buffer(name: &str) -> bool {
    BUFFER_NAMES.contains(&name.rsplit('.').next().unwrap_or(name))
}

/// A [`VarMap`] plus the seed its variables are initialised from.
#[derive(Clone)]
pub struct ParamStore {
    map: VarMap,
    seed: u64,
}

impl std::fmt::Debug for ParamStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParamStore")
            .field("seed", &self.seed)
            .field("vars", &self.names())
            .finish()
    }
}

fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Draws the initial values of a variable of shape `s` named `name`.
fn init_values(seed: u64, name: &str, s: &Shape, init: Init) -> Vec<f64> {
    let n = s.elem_count();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ fnv1a(name));
    let uniform = |rng: &mut ChaCha8Rng, lo: f64, up: f64| -> Vec<f64> {
        (0..n)
            .map(|_| lo + (up - lo) * rand::Rng::random::<f64>(rng))
            .collect()
    };
    let normal = |rng: &mut ChaCha8Rng, mean: f64, sd: f64| -> Vec<f64> {
        (0..n)
            .map(|_| {
                mean + sd * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
            })
            .collect()
    };
    match init {
        Init::Const(c) => vec![c; n],
        Init::Uniform { lo, up } => uniform(&mut rng, lo, up),
        Init::Randn { mean, stdev } => normal(&mut rng, mean, stdev),
        Init::Kaiming {
            dist,
            fan,
            non_linearity,
        } => {
            let std = non_linearity.gain() / (fan.for_shape(s).max(1) as f64).sqrt();
            match dist {
                candle_nn::init::NormalOrUniform::Uniform => {
                    let b = 3f64.sqrt() * std;
                    uniform(&mut rng, -b, b)
                }
                candle_nn::init::NormalOrUniform::Normal => normal(&mut rng, 0.0, std),
            }
        }
    }
}

struct Backend {
    map: VarMap,
    seed: u64,
}

impl SimpleBackend for Backend {
    fn get(
        &self,
        s: Shape,
        name: &str,
        h: Init,
        dtype: DType,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        let mut data = self.map.data().lock().expect("VarMap poisoned");
        if let Some(v) = data.get(name) {
            if v.shape() != &s {
                candle_core::bail!(
                    "parameter {name}: existing shape {:?}, requested {:?}",
                    v.shape(),
                    s
                );
            }
            return v.as_tensor().to_dtype(dtype);
        }
        let vals = init_values(self.seed, name, &s, h);
        let t = Tensor::from_vec(vals, s, dev)?.to_dtype(dtype)?;
        let v = Var::from_tensor(&t)?;
        let out = v.as_tensor().clone();
        data.insert(name.to_string(), v);
        Ok(out)
    }
    fn get_unchecked(
        &self,
        name: &str,
        dtype: DType,
        _dev: &Device,
    ) -> candle_core::Result<Tensor> {
        let data = self.map.data().lock().expect("VarMap poisoned");
        match data.get(name) {
            Some(v) => v.as_tensor().to_dtype(dtype),
            None => candle_core::bail!("parameter {name} not found"),
        }
    }
    fn contains_tensor(&self, name: &str) -> bool {
        self.map
            .data()
            .lock()
            .expect("VarMap poisoned")
            .contains_key(name)
    }
}

impl ParamStore {
    /// An empty store whose variables will be initialised from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            map: VarMap::new(),
            seed,
        }
    }

    /// A `VarBuilder` (CPU, `dtype`) that creates missing variables in this store.
    pub fn var_builder(&self, dtype: DType) -> VarBuilder<'static> {
        VarBuilder::from_backend(
            Box::new(Backend {
                map: self.map.clone(),
                seed: self.seed,
            }),
            dtype,
            Device::Cpu,
        )
    }

    /// The underlying `VarMap` (shared, not a copy).
    pub fn var_map(&self) -> &VarMap {
        &self.map
    }

    /// All variables, sorted by name (a stable order for optimisers and checkpoints).
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        let data = self.map.data().lock().expect("VarMap poisoned");
        let mut v: Vec<(String, Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// The variables that are trained: [`Self::named_vars`] without the buffers.
    pub fn trainable_vars(&self) -> Vec<(String, Var)> {
        let mut v = self.named_vars();
        v.retain(|(name, _)| !is_buffer(name));
        v
    }

    /// The buffers (module docs), sorted by name.
    pub fn buffers(&self) -> Vec<(String, Var)> {
        let mut v = self.named_vars();
        v.retain(|(name, _)| is_buffer(name));
        v
    }

    /// Variable names, sorted.
    pub fn names(&self) -> Vec<String> {
        self.named_vars().into_iter().map(|(k, _)| k).collect()
    }

    /// Total number of scalars in the store (parameters and buffers).
    pub fn num_params(&self) -> usize {
        self.named_vars().iter().map(|(_, v)| v.elem_count()).sum()
    }
}
