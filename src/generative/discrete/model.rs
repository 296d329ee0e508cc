//! The multi-factor categorical POMDP (pymdp's `A`, `B`, `C`, `D`, `E`, dependencies).
//!
//! Conventions (identical to pymdp 1.x):
//! - hidden-state factors `f = 0..F`, with `num_states[f]` levels;
//! - observation modalities `m = 0..M`, with `num_obs[m]` outcomes;
//! - `A[m]` has shape `[num_obs[m], num_states[d] for d in A_dependencies[m]]` and every
//!   column (fixed trailing index) sums to one over axis 0: `A[m][o, s…] = p(o | s…)`;
//! - `B[f]` has shape `[num_states[f], num_states[d] for d in B_dependencies[f], num_controls[f]]`
//!   with the action on the **last** axis: `B[f][s', s…, u] = p(s' | s…, u)`;
//! - `C[m]` are log-preferences over outcomes (`[num_obs[m]]`, or `[T, num_obs[m]]` for
//!   time-dependent preferences); pymdp's default is the uniform vector `1 / num_obs[m]`;
//! - `D[f]` is the initial-state prior (default uniform), `E` the policy prior
//!   (default uniform over the policy set, so it lives outside the model when absent);
//! - `pA`, `pB`, `pD` are optional Dirichlet concentration parameters of the same shapes;
//! - default dependencies: every modality depends on all factors, every factor on itself.
//!
//! A factor with `num_controls[f] == 1` is *uncontrolled*; its only action is `0`.

use super::tensor::Tensor;
use crate::error::{Error, Result};

/// Tolerance for "sums to one": pymdp validates with `np.isclose(sum, 1)`, i.e.
/// `|sum − 1| ≤ 1e-8 + 1e-5`; we use the same bound so pymdp models load unchanged.
pub const NORM_TOL: f64 = 1e-5 + 1e-8;

/// Arguments of [`DiscreteModel::new`]; `a` and `b` are required, everything else
/// takes pymdp's default when `None`.
#[derive(Debug, Clone, Default)]
pub struct ModelSpec {
    /// Likelihood tensors, one per modality, `[o, s_deps…]`.
    pub a: Vec<Tensor>,
    /// Transition tensors, one per factor, `[s_next, s_prev_deps…, u]`.
    pub b: Vec<Tensor>,
    /// Log-preferences per modality (default `1/num_obs[m]` everywhere, as pymdp).
    pub c: Option<Vec<Tensor>>,
    /// Initial-state priors per factor (default uniform).
    pub d: Option<Vec<Vec<f64>>>,
    /// Policy prior (length = number of policies; checked when policies are known).
    pub e: Option<Vec<f64>>,
    /// Dirichlet parameters over `A`.
    pub pa: Option<Vec<Tensor>>,
    /// Dirichlet parameters over `B`.
    pub pb: Option<Vec<Tensor>>,
    /// Dirichlet parameters over `D`.
    pub pd: Option<Vec<Vec<f64>>>,
    /// Factors each modality depends on (default: all factors).
    pub a_dependencies: Option<Vec<Vec<usize>>>,
    /// Factors each factor's transition depends on (default: itself only).
    pub b_dependencies: Option<Vec<Vec<usize>>>,
}

/// A validated multi-factor categorical POMDP.
///
/// Fields are public so that learning code can update `A`/`B`/`D` and their Dirichlet
/// parameters in place; call [`DiscreteModel::validate`] after editing them by hand.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteModel {
    /// Levels of each hidden-state factor.
    pub num_states: Vec<usize>,
    /// Outcomes of each observation modality.
    pub num_obs: Vec<usize>,
    /// Actions of each factor (1 for uncontrolled factors).
    pub num_controls: Vec<usize>,
    /// `A[m]`: `[num_obs[m], num_states[d]…]`, columns sum to 1.
    pub a: Vec<Tensor>,
    /// `B[f]`: `[num_states[f], num_states[d]…, num_controls[f]]`, columns sum to 1.
    pub b: Vec<Tensor>,
    /// `C[m]`: `[num_obs[m]]` or `[T, num_obs[m]]` log-preferences.
    pub c: Vec<Tensor>,
    /// `D[f]`: initial-state prior.
    pub d: Vec<Vec<f64>>,
    /// Optional policy prior `E` (uniform when `None`).
    pub e: Option<Vec<f64>>,
    /// Optional Dirichlet parameters over `A`.
    pub pa: Option<Vec<Tensor>>,
    /// Optional Dirichlet parameters over `B`.
    pub pb: Option<Vec<Tensor>>,
    /// Optional Dirichlet parameters over `D`.
    pub pd: Option<Vec<Vec<f64>>>,
    /// `A_dependencies[m]`: factors modality `m` depends on, in axis order.
    pub a_dependencies: Vec<Vec<usize>>,
    /// `B_dependencies[f]`: factors the transition of `f` depends on, in axis order.
    pub b_dependencies: Vec<Vec<usize>>,
}

fn fmt_idx(idx: &[usize]) -> String {
    format!("{idx:?}")
}

/// Checks every entry is finite and non-negative.
pub(crate) fn check_nonneg(what: &str, t: &Tensor) -> Result<()> {
    for (k, &x) in t.data().iter().enumerate() {
        if !x.is_finite() || x < 0.0 {
            return Err(Error::InvalidValue {
                what: what.into(),
                index: fmt_idx(&t.unravel(k)),
                value: format!("{x}"),
                reason: if x.is_finite() {
                    "negative entry".into()
                } else {
                    "not finite".into()
                },
            });
        }
    }
    Ok(())
}

/// Checks columns (sums over axis 0) equal one within [`NORM_TOL`].
pub(crate) fn check_columns(what: &str, t: &Tensor) -> Result<()> {
    let sums = t.sum_axis0();
    let trailing = &t.shape()[1..];
    let tail = Tensor::zeros(trailing.to_vec());
    for (j, &s) in sums.iter().enumerate() {
        if (s - 1.0).abs() > NORM_TOL || !s.is_finite() {
            let mut idx = vec!["..".to_string()];
            idx.extend(tail.unravel(j).iter().map(|i| i.to_string()));
            return Err(Error::NotNormalised {
                what: what.into(),
                index: format!("[{}]", idx.join(", ")),
                sum: s,
                tol: NORM_TOL,
            });
        }
    }
    Ok(())
}

fn check_vector(what: &str, v: &[f64], len: usize, normalised: bool) -> Result<()> {
    if v.len() != len {
        return Err(Error::Shape {
            what: what.into(),
            expected: format!("[{len}]"),
            found: format!("[{}]", v.len()),
        });
    }
    let t = Tensor::new(vec![len], v.to_vec())?;
    check_nonneg(what, &t)?;
    if normalised {
        check_columns(what, &t)?;
    }
    Ok(())
}

fn check_deps(what: &str, deps: &[Vec<usize>], count: usize, num_factors: usize) -> Result<()> {
    if deps.len() != count {
        return Err(Error::Shape {
            what: what.into(),
            expected: format!("{count} lists"),
            found: format!("{} lists", deps.len()),
        });
    }
    for (i, list) in deps.iter().enumerate() {
        if list.is_empty() {
            return Err(Error::Config(format!("{what}[{i}] is empty")));
        }
        for (j, &f) in list.iter().enumerate() {
            if f >= num_factors {
                return Err(Error::OutOfRange {
                    what: format!("{what}[{i}][{j}]"),
                    index: f,
                    bound: num_factors,
                });
            }
            if list[..j].contains(&f) {
                return Err(Error::Config(format!("{what}[{i}] lists factor {f} twice")));
            }
        }
    }
    Ok(())
}

impl DiscreteModel {
    /// Builds and validates a model, filling pymdp's defaults.
    ///
    /// `num_states` is read off `B[f]` at the position of `f` in `B_dependencies[f]`
    /// (as pymdp's `Agent` does), `num_obs[m] = A[m].shape[0]`,
    /// `num_controls[f] = B[f].shape[-1]`.
    ///
    /// # Errors
    /// [`Error::Shape`], [`Error::OutOfRange`], [`Error::InvalidValue`],
    /// [`Error::NotNormalised`] or [`Error::Config`], each naming the array and index.
    pub fn new(spec: ModelSpec) -> Result<Self> {
        let ModelSpec {
            a,
            b,
            c,
            d,
            e,
            pa,
            pb,
            pd,
            a_dependencies,
            b_dependencies,
        } = spec;
        let nf = b.len();
        let nm = a.len();
        if nf == 0 {
            return Err(Error::Config("B must hold at least one factor".into()));
        }
        if nm == 0 {
            return Err(Error::Config("A must hold at least one modality".into()));
        }
        let b_deps = b_dependencies.unwrap_or_else(|| (0..nf).map(|f| vec![f]).collect());
        check_deps("B_dependencies", &b_deps, nf, nf)?;
        let a_deps = a_dependencies.unwrap_or_else(|| vec![(0..nf).collect(); nm]);
        check_deps("A_dependencies", &a_deps, nm, nf)?;
        let mut num_states = Vec::with_capacity(nf);
        for (f, bf) in b.iter().enumerate() {
            let deps = &b_deps[f];
            if bf.ndim() != deps.len() + 2 {
                return Err(Error::Shape {
                    what: format!("B[{f}]"),
                    expected: format!(
                        "{} axes [s_next, {} dependency axes, u]",
                        deps.len() + 2,
                        deps.len()
                    ),
                    found: format!("{:?}", bf.shape()),
                });
            }
            let Some(pos) = deps.iter().position(|&x| x == f) else {
                return Err(Error::Config(format!(
                    "B_dependencies[{f}] = {deps:?} must contain factor {f} itself (pymdp infers num_states from it)"
                )));
            };
            num_states.push(bf.shape()[1 + pos]);
        }
        let num_controls: Vec<usize> = b
            .iter()
            .map(|bf| *bf.shape().last().unwrap_or(&0))
            .collect();
        let num_obs: Vec<usize> = a
            .iter()
            .map(|am| am.shape().first().copied().unwrap_or(0))
            .collect();
        let c = match c {
            Some(c) => c,
            None => num_obs
                .iter()
                .map(|&n| Tensor::filled(vec![n], 1.0 / n as f64))
                .collect(),
        };
        let d = match d {
            Some(d) => d,
            None => num_states
                .iter()
                .map(|&n| vec![1.0 / n as f64; n])
                .collect(),
        };
        let model = Self {
            num_states,
            num_obs,
            num_controls,
            a,
            b,
            c,
            d,
            e,
            pa,
            pb,
            pd,
            a_dependencies: a_deps,
            b_dependencies: b_deps,
        };
        model.validate()?;
        Ok(model)
    }

    /// Number of hidden-state factors.
    pub fn num_factors(&self) -> usize {
        self.num_states.len()
    }

    /// Number of observation modalities.
    pub fn num_modalities(&self) -> usize {
        self.num_obs.len()
    }

    /// Factors with more than one action (pymdp's `control_fac_idx`).
    pub fn control_factors(&self) -> Vec<usize> {
        (0..self.num_factors())
            .filter(|&f| self.num_controls[f] > 1)
            .collect()
    }

    /// Expected shape of `A[m]`.
    pub fn a_shape(&self, m: usize) -> Vec<usize> {
        let mut s = vec![self.num_obs[m]];
        s.extend(self.a_dependencies[m].iter().map(|&f| self.num_states[f]));
        s
    }

    /// Expected shape of `B[f]`.
    pub fn b_shape(&self, f: usize) -> Vec<usize> {
        let mut s = vec![self.num_states[f]];
        s.extend(self.b_dependencies[f].iter().map(|&d| self.num_states[d]));
        s.push(self.num_controls[f]);
        s
    }

    /// Re-checks every invariant (shapes, non-negativity, normalisation, dependencies).
    ///
    /// # Errors
    /// As [`DiscreteModel::new`].
    pub fn validate(&self) -> Result<()> {
        self.validate_sizes()?;
        self.validate_modalities()?;
        self.validate_factors()?;
        self.validate_priors()
    }

    /// Dependency lists, the number of modalities and factors, and no empty state or
    /// action axis.
    fn validate_sizes(&self) -> Result<()> {
        let nf = self.num_states.len();
        let nm = self.num_obs.len();
        check_deps("B_dependencies", &self.b_dependencies, nf, nf)?;
        check_deps("A_dependencies", &self.a_dependencies, nm, nf)?;
        if self.a.len() != nm || self.c.len() != nm {
            return Err(Error::Shape {
                what: "A / C".into(),
                expected: format!("{nm} modalities"),
                found: format!("A: {}, C: {}", self.a.len(), self.c.len()),
            });
        }
        if self.b.len() != nf || self.d.len() != nf || self.num_controls.len() != nf {
            return Err(Error::Shape {
                what: "B / D".into(),
                expected: format!("{nf} factors"),
                found: format!("B: {}, D: {}", self.b.len(), self.d.len()),
            });
        }
        for (f, &n) in self.num_states.iter().enumerate() {
            if n == 0 {
                return Err(Error::Config(format!("num_states[{f}] is 0")));
            }
            if self.num_controls[f] == 0 {
                return Err(Error::Config(format!(
                    "num_controls[{f}] is 0 (B[{f}] has an empty action axis)"
                )));
            }
        }
        Ok(())
    }

    /// `A[m]` (shape, non-negative, normalised columns) and `C[m]` (shape, finite) of
    /// every modality.
    fn validate_modalities(&self) -> Result<()> {
        let nm = self.num_obs.len();
        for m in 0..nm {
            if self.num_obs[m] == 0 {
                return Err(Error::Config(format!("num_obs[{m}] is 0")));
            }
            let name = format!("A[{m}]");
            let want = self.a_shape(m);
            if self.a[m].shape() != want.as_slice() {
                return Err(Error::Shape {
                    what: name,
                    expected: format!(
                        "{want:?} (num_obs[{m}], num_states of A_dependencies[{m}] = {:?})",
                        self.a_dependencies[m]
                    ),
                    found: format!("{:?}", self.a[m].shape()),
                });
            }
            check_nonneg(&name, &self.a[m])?;
            check_columns(&name, &self.a[m])?;
            let c = &self.c[m];
            let ok = match c.ndim() {
                1 => c.shape()[0] == self.num_obs[m],
                2 => c.shape()[1] == self.num_obs[m] && c.shape()[0] > 0,
                _ => false,
            };
            if !ok {
                return Err(Error::Shape {
                    what: format!("C[{m}]"),
                    expected: format!("[{}] or [T, {}]", self.num_obs[m], self.num_obs[m]),
                    found: format!("{:?}", c.shape()),
                });
            }
            if let Some(k) = c.data().iter().position(|x| !x.is_finite()) {
                return Err(Error::InvalidValue {
                    what: format!("C[{m}]"),
                    index: fmt_idx(&c.unravel(k)),
                    value: format!("{}", c.data()[k]),
                    reason: "not finite".into(),
                });
            }
        }
        Ok(())
    }

    /// `B[f]` (shape, non-negative, normalised columns) and `D[f]` of every factor.
    fn validate_factors(&self) -> Result<()> {
        let nf = self.num_states.len();
        for f in 0..nf {
            let name = format!("B[{f}]");
            let want = self.b_shape(f);
            if self.b[f].shape() != want.as_slice() {
                return Err(Error::Shape {
                    what: name,
                    expected: format!(
                        "{want:?} (s_next, B_dependencies[{f}] = {:?}, u)",
                        self.b_dependencies[f]
                    ),
                    found: format!("{:?}", self.b[f].shape()),
                });
            }
            check_nonneg(&name, &self.b[f])?;
            check_columns(&name, &self.b[f])?;
            check_vector(&format!("D[{f}]"), &self.d[f], self.num_states[f], true)?;
        }
        Ok(())
    }

    /// The optional habit prior `E` and the Dirichlet priors `pA`, `pB`, `pD`.
    fn validate_priors(&self) -> Result<()> {
        let (nf, nm) = (self.num_states.len(), self.num_obs.len());
        if let Some(e) = &self.e {
            let t = Tensor::new(vec![e.len()], e.clone())?;
            check_nonneg("E", &t)?;
            check_columns("E", &t)?;
        }
        if let Some(pa) = &self.pa {
            if pa.len() != nm {
                return Err(Error::Shape {
                    what: "pA".into(),
                    expected: format!("{nm} modalities"),
                    found: format!("{}", pa.len()),
                });
            }
            for (m, p) in pa.iter().enumerate() {
                if p.shape() != self.a[m].shape() {
                    return Err(Error::Shape {
                        what: format!("pA[{m}]"),
                        expected: format!("{:?}", self.a[m].shape()),
                        found: format!("{:?}", p.shape()),
                    });
                }
                check_nonneg(&format!("pA[{m}]"), p)?;
            }
        }
        if let Some(pb) = &self.pb {
            if pb.len() != nf {
                return Err(Error::Shape {
                    what: "pB".into(),
                    expected: format!("{nf} factors"),
                    found: format!("{}", pb.len()),
                });
            }
            for (f, p) in pb.iter().enumerate() {
                if p.shape() != self.b[f].shape() {
                    return Err(Error::Shape {
                        what: format!("pB[{f}]"),
                        expected: format!("{:?}", self.b[f].shape()),
                        found: format!("{:?}", p.shape()),
                    });
                }
                check_nonneg(&format!("pB[{f}]"), p)?;
            }
        }
        if let Some(pd) = &self.pd {
            if pd.len() != nf {
                return Err(Error::Shape {
                    what: "pD".into(),
                    expected: format!("{nf} factors"),
                    found: format!("{}", pd.len()),
                });
            }
            for (f, p) in pd.iter().enumerate() {
                check_vector(&format!("pD[{f}]"), p, self.num_states[f], false)?;
            }
        }
        Ok(())
    }

    /// `B[f][..., u]`, the transition tensor of factor `f` under action `u`, shape
    /// `[s_next, s_prev_deps…]`.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a bad factor or action.
    pub fn transition(&self, f: usize, u: usize) -> Result<Tensor> {
        let bf = self.b.get(f).ok_or(Error::OutOfRange {
            what: "factor".into(),
            index: f,
            bound: self.b.len(),
        })?;
        bf.slice_last(u).map_err(|_| Error::OutOfRange {
            what: format!("action of factor {f}"),
            index: u,
            bound: self.num_controls[f],
        })
    }

    /// Checks an action vector (one entry per factor) against `num_controls`.
    ///
    /// # Errors
    /// [`Error::Shape`] for a wrong length, [`Error::OutOfRange`] naming the factor.
    pub fn check_action(&self, what: &str, u: &[usize]) -> Result<()> {
        if u.len() != self.num_factors() {
            return Err(Error::Shape {
                what: what.into(),
                expected: format!("{} actions (one per factor)", self.num_factors()),
                found: format!("{}", u.len()),
            });
        }
        for (f, &uf) in u.iter().enumerate() {
            if uf >= self.num_controls[f] {
                return Err(Error::OutOfRange {
                    what: format!("{what}[{f}] (num_controls[{f}])"),
                    index: uf,
                    bound: self.num_controls[f],
                });
            }
        }
        Ok(())
    }

    /// Predictive state belief `q(s'_f) = Σ B[f][s', s_deps…, u_f] Π_d q(s_d)` for every
    /// factor (pymdp's `compute_expected_state`).
    ///
    /// Internal invariants: `qs` has one vector per factor of the right length and the
    /// actions are in range (use [`DiscreteModel::check_action`] on user input).
    pub fn predict_states(&self, qs: &[Vec<f64>], u: &[usize]) -> Vec<Vec<f64>> {
        let mut scratch = Vec::new();
        (0..self.num_factors())
            .map(|f| {
                let bu = self.b[f].slice_last(u[f]).expect("action checked");
                let xs: Vec<&[f64]> = self.b_dependencies[f]
                    .iter()
                    .map(|&d| qs[d].as_slice())
                    .collect();
                let mut out = vec![0.0; self.num_states[f]];
                super::tensor::contract_trailing(
                    bu.data(),
                    bu.shape(),
                    &xs,
                    &mut out,
                    &mut scratch,
                );
                out
            })
            .collect()
    }
}
