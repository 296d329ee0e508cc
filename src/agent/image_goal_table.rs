//! Table I of paper 000 from episode outcomes: SR, SPL and DTS per difficulty and in
//! total, each with a 95 % confidence interval (Wilson's score interval for SR, the normal
//! interval `± 1.96 s/√n` for the means).

use super::image_goal::{DIFFICULTIES, EpisodeOutcome};
use crate::world::episode::Difficulty;
use serde::{Deserialize, Serialize};

/// A mean with its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Point estimate.
    pub mean: f64,
    /// Lower end of the 95 % interval.
    pub lo: f64,
    /// Upper end of the 95 % interval.
    pub hi: f64,
}

const Z95: f64 = 1.959_963_984_540_054;

/// Wilson's 95 % score interval for `k` successes in `n` trials (NaN for `n = 0`).
pub fn wilson(k: usize, n: usize) -> Estimate {
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * nf)) / (1.0 + z2 / nf);
    let half = Z95 / (1.0 + z2 / nf) * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Estimate {
        mean: p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
    }
}

/// Mean and normal 95 % interval of `v` (unbiased variance; a zero-width interval for one
/// value, NaN for none).
pub fn mean_ci(v: &[f64]) -> Estimate {
    let n = v.len() as f64;
    if v.is_empty() {
        return Estimate {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let half = Z95 * (var / n).sqrt();
    Estimate {
        mean: m,
        lo: m - half,
        hi: m + half,
    }
}

/// SR, SPL and both DTS of a set of episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalSummary {
    /// Episodes.
    pub n: usize,
    /// Success rate.
    pub sr: Estimate,
    /// SPL.
    pub spl: Estimate,
    /// Paper 000's DTS (closest distance).
    pub dts: Estimate,
    /// Habitat's DTS (final geodesic distance).
    pub dts_habitat: Estimate,
}

impl GoalSummary {
    /// The summary of `outcomes`.
    pub fn of<'a>(outcomes: impl IntoIterator<Item = &'a EpisodeOutcome>) -> Self {
        let v: Vec<&EpisodeOutcome> = outcomes.into_iter().collect();
        let k = v.iter().filter(|o| o.success).count();
        let col = |f: fn(&EpisodeOutcome) -> f64| v.iter().map(|o| f(o)).collect::<Vec<_>>();
        Self {
            n: v.len(),
            sr: wilson(k, v.len()),
            spl: mean_ci(&col(|o| o.spl)),
            dts: mean_ci(&col(|o| o.dts)),
            dts_habitat: mean_ci(&col(|o| o.dts_habitat)),
        }
    }
}

/// Per-difficulty and total summaries of one method.
pub fn summarise(outcomes: &[EpisodeOutcome]) -> ([GoalSummary; 3], GoalSummary) {
    let by = |d: Difficulty| GoalSummary::of(outcomes.iter().filter(|o| o.episode.difficulty == d));
    (DIFFICULTIES.map(by), GoalSummary::of(outcomes))
}

fn cell_pct(e: &Estimate) -> String {
    format!(
        "{:.1}% [{:.0}, {:.0}]",
        100.0 * e.mean,
        100.0 * e.lo,
        100.0 * e.hi
    )
}

fn cell(e: &Estimate) -> String {
    format!("{:.3} ± {:.3}", e.mean, (e.hi - e.lo) / 2.0)
}

/// A Table I–style markdown table: one row per `(method, outcomes)`; SR with its Wilson
/// interval (percent), SPL and DTS as mean ± the 95 % half-width; Habitat's DTS for the total.
pub fn markdown_table(rows: &[(String, Vec<EpisodeOutcome>)]) -> String {
    let mut s = String::from(
        "| method | Easy SR | Easy SPL | Easy DTS | Medium SR | Medium SPL | Medium DTS | Hard SR | \
         Hard SPL | Hard DTS | Total SR | Total SPL | Total DTS | Total DTS (Habitat) |\n",
    );
    s.push_str(&format!("|---{}|\n", "|---".repeat(13)));
    for (name, out) in rows {
        let (per, total) = summarise(out);
        s.push_str(&format!("| {name} "));
        for g in per.iter().chain(std::iter::once(&total)) {
            s.push_str(&format!(
                "| {} | {} | {} ",
                cell_pct(&g.sr),
                cell(&g.spl),
                cell(&g.dts)
            ));
        }
        s.push_str(&format!("| {} |\n", cell(&total.dts_habitat)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_match_closed_forms() {
        // Wilson interval for 7 / 10 (textbook value 0.3968 – 0.8922).
        let w = wilson(7, 10);
        assert!(
            (w.lo - 0.396_77).abs() < 1e-4 && (w.hi - 0.892_20).abs() < 1e-4,
            "{w:?}"
        );
        let w0 = wilson(0, 20);
        assert_eq!(w0.lo, 0.0);
        assert!((w0.hi - 0.161_13).abs() < 1e-4, "{w0:?}");
        assert!(wilson(0, 0).mean.is_nan());
        let m = mean_ci(&[1.0, 2.0, 3.0, 4.0]);
        // s = 1.2910, half = 1.96 · s / 2
        assert!((m.mean - 2.5).abs() < 1e-15 && (m.hi - 2.5 - 1.959_964 * 0.645_497).abs() < 1e-5);
        assert_eq!(mean_ci(&[3.0]).lo, 3.0);
    }
}
