//! Policy sets: pymdp's enumeration order and explicit lists, flat ([`Policies`], what
//! the evaluators iterate over) and one by one ([`DiscretePolicy`], the generic
//! [`Policy`] of the [`Planner`](crate::planning::Planner) and the
//! [`Agent`](crate::agent::Agent)).
//!
//! A policy is a sequence of multi-actions `π = [[u_{t,f} for f] for t < L]`.
//! [`Policies::enumerate`] reproduces pymdp's `control.construct_policies`: a mixed-radix
//! count over the flat list `(t0 f0, t0 f1, …, t0 f_{F−1}, t1 f0, …)` of `num_controls`
//! with the **last entry varying fastest** (`itertools.product`); uncontrolled factors
//! (one control) are always `0`.
//!
//! ```
//! use actinf::planning::discrete::Policies;
//! let p = Policies::enumerate(&[2, 1, 3], 1).unwrap();
//! assert_eq!(p.len(), 6);
//! assert_eq!(p.policy(0), &[0, 0, 0]);
//! assert_eq!(p.policy(1), &[0, 0, 1]); // last factor fastest
//! assert_eq!(p.policy(3), &[1, 0, 0]);
//! ```

use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::planning::Policy;

/// A discrete policy: `[t][factor]` actions, the generic [`Policy`] of a
/// [`DiscreteModel`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiscretePolicy(pub Vec<Vec<usize>>);

impl DiscretePolicy {
    /// A one-step policy.
    pub fn single(action: Vec<usize>) -> Self {
        Self(vec![action])
    }

    /// Every policy of length `len` in pymdp's enumeration order.
    ///
    /// # Errors
    /// As [`Policies::enumerate`].
    pub fn enumerate(model: &DiscreteModel, len: usize) -> Result<Vec<Self>> {
        Ok(Policies::enumerate(&model.num_controls, len)?
            .to_nested()
            .into_iter()
            .map(Self)
            .collect())
    }
}

impl Policy for DiscretePolicy {
    type Action = Vec<usize>;
    fn first_action(&self) -> Vec<usize> {
        self.0[0].clone()
    }
    fn horizon(&self) -> usize {
        self.0.len()
    }
}

/// A set of policies of common horizon, stored flat (`[policy][t][factor]`, row-major).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Policies {
    horizon: usize,
    num_factors: usize,
    data: Vec<usize>,
}

impl Policies {
    /// All policies of length `policy_len` in pymdp's order.
    ///
    /// # Errors
    /// [`Error::Config`] for `policy_len == 0`, a zero control count, or more than
    /// 10⁷ policies.
    pub fn enumerate(num_controls: &[usize], policy_len: usize) -> Result<Self> {
        if policy_len == 0 {
            return Err(Error::Config("policy_len must be at least 1".into()));
        }
        if num_controls.is_empty() || num_controls.contains(&0) {
            return Err(Error::Config(format!(
                "num_controls {num_controls:?} must be non-empty and positive"
            )));
        }
        let radices: Vec<usize> = (0..policy_len)
            .flat_map(|_| num_controls.iter().copied())
            .collect();
        let count = radices.iter().try_fold(1usize, |a, &r| a.checked_mul(r)).filter(|&c| c <= 10_000_000).ok_or_else(|| Error::Config(format!("too many policies for num_controls {num_controls:?} and policy_len {policy_len}")))?;
        let width = radices.len();
        let mut data = vec![0usize; count * width];
        let mut digits = vec![0usize; width];
        for p in 0..count {
            data[p * width..(p + 1) * width].copy_from_slice(&digits);
            for k in (0..width).rev() {
                digits[k] += 1;
                if digits[k] < radices[k] {
                    break;
                }
                digits[k] = 0;
            }
        }
        Ok(Self {
            horizon: policy_len,
            num_factors: num_controls.len(),
            data,
        })
    }

    /// An explicit list `[policy][t][factor]`, checked against `num_controls`.
    ///
    /// # Errors
    /// [`Error::Shape`] for an empty list, ragged horizons or wrong factor counts,
    /// [`Error::OutOfRange`] naming `policies[p][t][f]` for an action outside `num_controls[f]`.
    pub fn from_list(list: &[Vec<Vec<usize>>], num_controls: &[usize]) -> Result<Self> {
        let Some(first) = list.first() else {
            return Err(Error::Shape {
                what: "policies".into(),
                expected: "at least one policy".into(),
                found: "0".into(),
            });
        };
        let horizon = first.len();
        if horizon == 0 {
            return Err(Error::Shape {
                what: "policies[0]".into(),
                expected: "at least one time step".into(),
                found: "0".into(),
            });
        }
        let nf = num_controls.len();
        let mut data = Vec::with_capacity(list.len() * horizon * nf);
        for (p, pol) in list.iter().enumerate() {
            if pol.len() != horizon {
                return Err(Error::Shape {
                    what: format!("policies[{p}]"),
                    expected: format!("{horizon} time steps"),
                    found: format!("{}", pol.len()),
                });
            }
            for (t, step) in pol.iter().enumerate() {
                if step.len() != nf {
                    return Err(Error::Shape {
                        what: format!("policies[{p}][{t}]"),
                        expected: format!("{nf} actions (one per factor)"),
                        found: format!("{}", step.len()),
                    });
                }
                for (f, &u) in step.iter().enumerate() {
                    if u >= num_controls[f] {
                        return Err(Error::OutOfRange {
                            what: format!("policies[{p}][{t}][{f}] (num_controls[{f}])"),
                            index: u,
                            bound: num_controls[f],
                        });
                    }
                    data.push(u);
                }
            }
        }
        Ok(Self {
            horizon,
            num_factors: nf,
            data,
        })
    }

    /// A list of [`DiscretePolicy`]s as one flat set, checked against `num_controls`.
    ///
    /// # Errors
    /// As [`Policies::from_list`].
    pub fn from_discrete(list: &[DiscretePolicy], num_controls: &[usize]) -> Result<Self> {
        let nested: Vec<Vec<Vec<usize>>> = list.iter().map(|p| p.0.clone()).collect();
        Self::from_list(&nested, num_controls)
    }

    /// Number of policies.
    pub fn len(&self) -> usize {
        self.data.len() / (self.horizon * self.num_factors)
    }

    /// True when there is no policy (never, for a constructed set).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Policy length `L`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of factors per multi-action.
    pub fn num_factors(&self) -> usize {
        self.num_factors
    }

    /// Policy `p` flat: `L · F` actions, time-major.
    pub fn policy(&self, p: usize) -> &[usize] {
        let w = self.horizon * self.num_factors;
        &self.data[p * w..(p + 1) * w]
    }

    /// The multi-action of policy `p` at step `t`.
    pub fn action(&self, p: usize, t: usize) -> &[usize] {
        let w = self.horizon * self.num_factors;
        let o = p * w + t * self.num_factors;
        &self.data[o..o + self.num_factors]
    }

    /// Nested `[policy][t][factor]` lists (JSON-friendly).
    pub fn to_nested(&self) -> Vec<Vec<Vec<usize>>> {
        (0..self.len())
            .map(|p| {
                (0..self.horizon)
                    .map(|t| self.action(p, t).to_vec())
                    .collect()
            })
            .collect()
    }
}
