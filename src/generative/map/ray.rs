//! The voxels a ray crosses: 3-D DDA (Amanatides & Woo 1987) with OctoMap's rounding, so that
//! our free-space updates name exactly the voxels OctoMap's `computeRayKeys` names.

use super::key::{KeyCoder, OcTreeKey};

/// `|v|` as OctoMap's `Vector3::norm` computes it: the squared sum in single precision,
/// the square root in double.
#[inline]
pub(crate) fn norm(v: [f32; 3]) -> f64 {
    ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt()
}

#[inline]
pub(crate) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Appends to `ray` the keys of the voxels from `origin`'s voxel (included) to `end`'s voxel
/// (excluded) along the segment, and returns `false` (appending nothing) when either point
/// lies outside the map. When both points share a voxel nothing is appended.
pub fn ray_keys(
    coder: &KeyCoder,
    origin: [f32; 3],
    end: [f32; 3],
    ray: &mut Vec<OcTreeKey>,
) -> bool {
    for_each_ray_key(coder, origin, end, |k| ray.push(k))
}

/// [`ray_keys`] handing each key to `visit` instead of collecting them.
#[inline(always)]
pub fn for_each_ray_key(
    coder: &KeyCoder,
    origin: [f32; 3],
    end: [f32; 3],
    mut visit: impl FnMut(OcTreeKey),
) -> bool {
    let (Some(key_origin), Some(key_end)) = (coder.point_to_key(origin), coder.point_to_key(end))
    else {
        return false;
    };
    if key_origin == key_end {
        return true;
    }
    visit(key_origin);
    let mut direction = sub(end, origin);
    let length = norm(direction) as f32;
    for d in &mut direction {
        *d /= length;
    }
    let resolution = coder.resolution();
    let mut step = [0i32; 3];
    let mut t_max = [f64::MAX; 3];
    let mut t_delta = [f64::MAX; 3];
    for i in 0..3 {
        step[i] = if direction[i] > 0.0 {
            1
        } else if direction[i] < 0.0 {
            -1
        } else {
            0
        };
        if step[i] != 0 {
            // The voxel border the ray leaves through, as OctoMap rounds it.
            let border = coder.key_to_coord(key_origin.0[i])
                + ((step[i] as f64 * resolution * 0.5) as f32) as f64;
            t_max[i] = (border - origin[i] as f64) / direction[i] as f64;
            t_delta[i] = resolution / direction[i].abs() as f64;
        }
    }
    // The traversal state lives in scalars so that it stays in registers (an indexed array
    // on the stack costs a store-forwarding stall per step).
    let (mut t0, mut t1, mut t2) = (t_max[0], t_max[1], t_max[2]);
    let (d0, d1, d2) = (t_delta[0], t_delta[1], t_delta[2]);
    let (s0, s1, s2) = (step[0] as i16, step[1] as i16, step[2] as i16);
    let [mut k0, mut k1, mut k2] = key_origin.0;
    let [e0, e1, e2] = key_end.0;
    let length = length as f64;
    // The axis whose border comes first (OctoMap's comparisons); its `t` is the minimum of
    // the three (ties give the same value), the distance travelled at that border.
    let select = |t0: f64, t1: f64, t2: f64| {
        if t0 < t1 {
            if t0 < t2 { 0 } else { 2 }
        } else if t1 < t2 {
            1
        } else {
            2
        }
    };
    let mut dim = select(t0, t1, t2);
    loop {
        match dim {
            0 => {
                k0 = k0.wrapping_add_signed(s0);
                t0 += d0;
            }
            1 => {
                k1 = k1.wrapping_add_signed(s1);
                t1 += d1;
            }
            _ => {
                k2 = k2.wrapping_add_signed(s2);
                t2 += d2;
            }
        }
        if k0 == e0 && k1 == e1 && k2 == e2 {
            return true;
        }
        dim = select(t0, t1, t2);
        // Rounding can step past the end voxel; stop once beyond the segment.
        let travelled = match dim {
            0 => t0,
            1 => t1,
            _ => t2,
        };
        if travelled > length {
            return true;
        }
        visit(OcTreeKey([k0, k1, k2]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: sample the segment densely and collect the voxels it visits.
    fn sampled(coder: &KeyCoder, a: [f32; 3], b: [f32; 3]) -> Vec<OcTreeKey> {
        let mut out: Vec<OcTreeKey> = Vec::new();
        for s in 0..=20000 {
            let t = s as f64 / 20000.0;
            let p = [0, 1, 2].map(|i| (a[i] as f64 + t * (b[i] as f64 - a[i] as f64)) as f32);
            let k = coder.point_to_key(p).unwrap();
            if out.last() != Some(&k) {
                out.push(k);
            }
        }
        out.pop(); // the end voxel is not a free cell
        out
    }

    #[test]
    fn dda_visits_the_voxels_a_dense_sampling_visits() {
        let coder = KeyCoder::new(0.1).unwrap();
        let cases = [
            ([0.05f32, 0.05, 0.05], [1.23f32, 0.47, -0.31]),
            ([-0.33, 0.71, 0.88], [0.12, -1.9, 0.2]),
            ([0.55, 0.55, 0.55], [0.55, 2.53, 0.55]),
        ];
        for (a, b) in cases {
            let mut ray = Vec::new();
            assert!(ray_keys(&coder, a, b, &mut ray));
            assert_eq!(ray, sampled(&coder, a, b), "{a:?} -> {b:?}");
        }
    }

    #[test]
    fn same_voxel_and_out_of_map_rays() {
        let coder = KeyCoder::new(0.1).unwrap();
        let mut ray = Vec::new();
        assert!(ray_keys(
            &coder,
            [0.01, 0.01, 0.01],
            [0.02, 0.03, 0.04],
            &mut ray
        ));
        assert!(ray.is_empty());
        assert!(!ray_keys(&coder, [0.0; 3], [1e6, 0.0, 0.0], &mut ray));
        assert!(ray.is_empty());
    }
}
