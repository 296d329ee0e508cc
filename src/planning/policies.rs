//! Policy families for open-loop planning: action sequences, repeated-action
//! policies ("turn left for K steps", as in the seed papers) and continuous
//! action grids (each candidate held for the horizon, as cpomdp's selector).
//!
//! ```
//! use actinf::planning::Policy;
//! use actinf::planning::policies::{ActionPlan, action_grid, all_sequences, repeated};
//! assert_eq!(all_sequences(&["left", "right"], 3)?.len(), 8);
//! let turn = repeated(&["left", "right"], 4)?; // "turn left for 4 steps", "turn right …"
//! assert_eq!(turn[0].actions(), &["left"; 4]);
//! let grid = action_grid(&[-1.0], &[1.0], 5, 3)?; // u ∈ {−1, −½, 0, ½, 1}, held 3 steps
//! assert_eq!(grid[1].first_action()[0], -0.5);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::Policy;
use crate::{Error, Result};
use nalgebra::DVector;

/// An open-loop plan: the actions `u_0, …, u_{H−1}` applied over the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionPlan<A> {
    actions: Vec<A>,
}

impl<A: Clone> ActionPlan<A> {
    /// A plan from an explicit, non-empty sequence of actions.
    pub fn sequence(actions: Vec<A>) -> Result<Self> {
        if actions.is_empty() {
            return Err(Error::Config("a plan needs at least one action".into()));
        }
        Ok(Self { actions })
    }

    /// The same action repeated for `steps ≥ 1` steps.
    pub fn repeat(action: A, steps: usize) -> Result<Self> {
        if steps == 0 {
            return Err(Error::Config(
                "a repeated-action plan needs at least one step".into(),
            ));
        }
        Ok(Self {
            actions: vec![action; steps],
        })
    }

    /// The actions, in order.
    pub fn actions(&self) -> &[A] {
        &self.actions
    }

    /// Number of steps (`≥ 1`).
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Always false (a plan has at least one action).
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

impl<A: Clone> Policy for ActionPlan<A> {
    type Action = A;
    fn first_action(&self) -> A {
        self.actions[0].clone()
    }
    fn horizon(&self) -> usize {
        self.actions.len()
    }
}

/// Every sequence of length `horizon` over `actions` (`|actions|^horizon`
/// plans, in lexicographic order: the last step varies fastest).
pub fn all_sequences<A: Clone>(actions: &[A], horizon: usize) -> Result<Vec<ActionPlan<A>>> {
    if actions.is_empty() || horizon == 0 {
        return Err(Error::Config(
            "all_sequences needs at least one action and horizon ≥ 1".into(),
        ));
    }
    let count = actions
        .len()
        .checked_pow(horizon as u32)
        .filter(|c| *c <= 1 << 20)
        .ok_or_else(|| {
            Error::Config(format!(
                "{}^{horizon} policies is too many to enumerate",
                actions.len()
            ))
        })?;
    let mut out = Vec::with_capacity(count);
    for mut code in 0..count {
        let mut seq = vec![actions[0].clone(); horizon];
        for t in (0..horizon).rev() {
            seq[t] = actions[code % actions.len()].clone();
            code /= actions.len();
        }
        out.push(ActionPlan { actions: seq });
    }
    Ok(out)
}

/// One repeated-action plan per action: "do `a` for `steps` steps".
pub fn repeated<A: Clone>(actions: &[A], steps: usize) -> Result<Vec<ActionPlan<A>>> {
    actions
        .iter()
        .map(|a| ActionPlan::repeat(a.clone(), steps))
        .collect()
}

/// A continuous action grid: the Cartesian product of `k` evenly spaced values
/// per control dimension between `lo[d]` and `hi[d]` (inclusive; `k = 1` gives
/// the midpoint), each point held for `horizon` steps.
pub fn action_grid(
    lo: &[f64],
    hi: &[f64],
    k: usize,
    horizon: usize,
) -> Result<Vec<ActionPlan<DVector<f64>>>> {
    if lo.len() != hi.len() || lo.is_empty() {
        return Err(Error::Shape {
            what: "action grid bounds".into(),
            expected: format!("lo and hi of equal, non-zero length (lo has {})", lo.len()),
            found: hi.len().to_string(),
        });
    }
    for (d, (l, h)) in lo.iter().zip(hi).enumerate() {
        if !(l.is_finite() && h.is_finite() && l <= h) {
            return Err(Error::InvalidValue {
                what: "action grid bounds".into(),
                index: format!("[{d}]"),
                value: format!("[{l}, {h}]"),
                reason: "bounds must be finite with lo ≤ hi".into(),
            });
        }
    }
    if k == 0 {
        return Err(Error::Config("an action grid needs k ≥ 1 points".into()));
    }
    let axis = |d: usize| -> Vec<f64> {
        if k == 1 {
            vec![0.5 * (lo[d] + hi[d])]
        } else {
            (0..k)
                .map(|i| lo[d] + (hi[d] - lo[d]) * i as f64 / (k - 1) as f64)
                .collect()
        }
    };
    let axes: Vec<Vec<f64>> = (0..lo.len()).map(axis).collect();
    let points: Vec<DVector<f64>> = all_sequences(&(0..k).collect::<Vec<_>>(), lo.len())?
        .into_iter()
        .map(|idx| DVector::from_fn(lo.len(), |d, _| axes[d][idx.actions()[d]]))
        .collect();
    points
        .into_iter()
        .map(|u| ActionPlan::repeat(u, horizon))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_have_the_right_members() {
        let s = all_sequences(&[0, 1, 2], 2).unwrap();
        assert_eq!(s.len(), 9);
        assert_eq!(s[5].actions(), &[1, 2]);
        let r = repeated(&["left", "right"], 3).unwrap();
        assert_eq!(r[1].actions(), &["right"; 3]);
        assert_eq!(r[1].horizon(), 3);
        let g = action_grid(&[-1.0, 0.0], &[1.0, 2.0], 3, 4).unwrap();
        assert_eq!(g.len(), 9);
        assert_eq!(g[5].first_action().as_slice(), &[0.0, 2.0]);
        assert_eq!(g[5].horizon(), 4);
        assert!(action_grid(&[1.0], &[0.0], 3, 1).is_err());
        assert!(ActionPlan::<u8>::sequence(vec![]).is_err());
        assert!(ActionPlan::repeat(1, 0).is_err());
        assert!(all_sequences(&[0, 1], 40).is_err());
    }
}
