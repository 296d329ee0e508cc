//! Timestamp association as in TUM's `associate.py`.

/// Associates two sorted-or-unsorted timestamp lists: every pair `(a, b)` with
/// `|a − (b + offset)| < max_difference` is a candidate; candidates are taken greedily
/// in ascending `(difference, a, b)` order, each timestamp used at most once. Returns
/// index pairs `(i, j)` into `first` and `second`, sorted by `first[i]`.
///
/// Complexity: O((n + m) log(n + m) + K log K) for K candidates (a sliding window
/// instead of associate.py's all-pairs scan, with the same result).
pub fn associate(
    first: &[f64],
    second: &[f64],
    offset: f64,
    max_difference: f64,
) -> Vec<(usize, usize)> {
    let mut order: Vec<usize> = (0..second.len()).collect();
    order.sort_by(|&x, &y| second[x].total_cmp(&second[y]));
    let shifted: Vec<f64> = order.iter().map(|&j| second[j] + offset).collect();
    let mut cands: Vec<(f64, f64, f64, usize, usize)> = Vec::new();
    for (i, &a) in first.iter().enumerate() {
        let lo = shifted.partition_point(|&b| b <= a - max_difference);
        for (k, &b) in shifted.iter().enumerate().skip(lo) {
            if b >= a + max_difference {
                break;
            }
            let d = (a - b).abs();
            if d < max_difference {
                let j = order[k];
                cands.push((d, a, second[j], i, j));
            }
        }
    }
    cands.sort_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then(x.1.total_cmp(&y.1))
            .then(x.2.total_cmp(&y.2))
    });
    let mut used_a = vec![false; first.len()];
    let mut used_b = vec![false; second.len()];
    let mut out = Vec::new();
    for (_, _, _, i, j) in cands {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            out.push((i, j));
        }
    }
    out.sort_by(|x, y| {
        first[x.0]
            .total_cmp(&first[y.0])
            .then(second[x.1].total_cmp(&second[y.1]))
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// associate.py's all-pairs algorithm, transcribed for comparison.
    fn brute(first: &[f64], second: &[f64], offset: f64, md: f64) -> Vec<(usize, usize)> {
        let mut c = Vec::new();
        for (i, &a) in first.iter().enumerate() {
            for (j, &b) in second.iter().enumerate() {
                let d = (a - (b + offset)).abs();
                if d < md {
                    c.push((d, a, b, i, j));
                }
            }
        }
        c.sort_by(|x, y| {
            x.0.total_cmp(&y.0)
                .then(x.1.total_cmp(&y.1))
                .then(x.2.total_cmp(&y.2))
        });
        let (mut ua, mut ub, mut out) =
            (vec![false; first.len()], vec![false; second.len()], vec![]);
        for (_, _, _, i, j) in c {
            if !ua[i] && !ub[j] {
                ua[i] = true;
                ub[j] = true;
                out.push((i, j));
            }
        }
        out.sort_by(|x, y| first[x.0].total_cmp(&first[y.0]));
        out
    }

    #[test]
    fn hand_example_and_brute_force() {
        let rgb = [1.000, 1.033, 1.066, 1.100];
        let depth = [1.010, 1.040, 1.045, 1.200];
        // 1.000-1.010 (0.010), 1.033-1.040 (0.007), 1.066-1.045 (0.021 > 0.02, out), 1.100 none.
        assert_eq!(associate(&rgb, &depth, 0.0, 0.02), vec![(0, 0), (1, 1)]);
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let a: Vec<f64> = (0..40).map(|_| rng.random_range(0.0..1.0)).collect();
            let b: Vec<f64> = (0..30).map(|_| rng.random_range(0.0..1.0)).collect();
            let off = rng.random_range(-0.01..0.01);
            assert_eq!(associate(&a, &b, off, 0.02), brute(&a, &b, off, 0.02));
        }
    }
}
