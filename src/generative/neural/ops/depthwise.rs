//! Direct kernels for depthwise convolution (`groups = C = O`, MBConv's `k×k` stage).
//!
//! Through im2col + GEMM a depthwise layer is `C` GEMMs of one row each — thousands of
//! tiny calls per step, each paying the GEMM's set-up and thread hand-off. Here each
//! `(n, c)` plane is convolved directly in NCHW layout, planes in parallel:
//!
//! * forward `y[n,c,oy,ox] = b[c] + Σ_{i,j} w[c,i,j] · x[n,c,oy·s−p+i, ox·s−p+j]`,
//! * input gradient `∂x[n,c,iy,ix] = Σ w[c,i,j] · ∂y[n,c,oy,ox]` over `iy = oy·s−p+i`,
//!   `ix = ox·s−p+j`,
//! * weight gradient `∂w[c,i,j] = Σ_n Σ_{oy,ox} ∂y[n,c,oy,ox] · x[n,c,oy·s−p+i, ox·s−p+j]`
//!   (channels in parallel, each summed in a fixed order, so results do not depend on
//!   scheduling).
//!
//! Zero padding; any stride and odd or even size (the geometry of [`ConvGeom`]).

use super::kernels::ConvGeom;
use candle_core::WithDType;
use rayon::prelude::*;

/// For kernel column `j`, the output columns whose input column lies inside the image and
/// the input column of the first of them.
fn cols(g: &ConvGeom, j: usize) -> (usize, usize) {
    ConvGeom::valid_range(g.wo, g.w, g.sw, g.pw, j)
}

/// The input row of output row `oy` and kernel row `i`, if inside the image.
fn in_row(g: &ConvGeom, oy: usize, i: usize) -> Option<usize> {
    (oy * g.sh + i).checked_sub(g.ph).filter(|r| *r < g.h)
}

/// One output plane from one input plane and its `kh×kw` kernel.
fn plane_forward<T: WithDType>(g: &ConvGeom, x: &[T], w: &[T], b: T, y: &mut [T]) {
    y.fill(b);
    for oy in 0..g.ho {
        let yr = &mut y[oy * g.wo..(oy + 1) * g.wo];
        for i in 0..g.kh {
            let Some(iy) = in_row(g, oy, i) else { continue };
            let xr = &x[iy * g.w..(iy + 1) * g.w];
            for j in 0..g.kw {
                let wv = w[i * g.kw + j];
                let (lo, hi) = cols(g, j);
                for ox in lo..hi {
                    yr[ox] += wv * xr[ox * g.sw + j - g.pw];
                }
            }
        }
    }
}

/// `y (N, C, Ho, Wo)` of a depthwise convolution of `x (N, C, H, W)` with `w (C, 1, kh, kw)`.
pub(crate) fn forward<T: WithDType>(
    g: &ConvGeom,
    n: usize,
    x: &[T],
    w: &[T],
    bias: Option<&[T]>,
) -> Vec<T> {
    let (hw_in, hw_out, kk) = (g.h * g.w, g.ho * g.wo, g.kh * g.kw);
    let mut y = vec![T::from_f64(0.0); n * g.c * hw_out];
    if hw_out == 0 {
        return y;
    }
    y.par_chunks_mut(hw_out).enumerate().for_each(|(p, yp)| {
        let c = p % g.c;
        let b = bias.map_or(T::from_f64(0.0), |b| b[c]);
        plane_forward(
            g,
            &x[p * hw_in..(p + 1) * hw_in],
            &w[c * kk..(c + 1) * kk],
            b,
            yp,
        );
    });
    y
}

/// `∂x (N, C, H, W)` from `∂y (N, C, Ho, Wo)` and `w (C, 1, kh, kw)`.
pub(crate) fn input_grad<T: WithDType>(g: &ConvGeom, n: usize, gy: &[T], w: &[T]) -> Vec<T> {
    let (hw_in, hw_out, kk) = (g.h * g.w, g.ho * g.wo, g.kh * g.kw);
    let mut dx = vec![T::from_f64(0.0); n * g.c * hw_in];
    if hw_in == 0 {
        return dx;
    }
    dx.par_chunks_mut(hw_in).enumerate().for_each(|(p, dxp)| {
        let c = p % g.c;
        let (gyp, wc) = (&gy[p * hw_out..(p + 1) * hw_out], &w[c * kk..(c + 1) * kk]);
        for oy in 0..g.ho {
            let gr = &gyp[oy * g.wo..(oy + 1) * g.wo];
            for i in 0..g.kh {
                let Some(iy) = in_row(g, oy, i) else { continue };
                let xr = &mut dxp[iy * g.w..(iy + 1) * g.w];
                for j in 0..g.kw {
                    let wv = wc[i * g.kw + j];
                    let (lo, hi) = cols(g, j);
                    for ox in lo..hi {
                        xr[ox * g.sw + j - g.pw] += wv * gr[ox];
                    }
                }
            }
        }
    });
    dx
}

/// `∂w (C, 1, kh, kw)` from `∂y (N, C, Ho, Wo)` and `x (N, C, H, W)`.
pub(crate) fn weight_grad<T: WithDType>(g: &ConvGeom, n: usize, gy: &[T], x: &[T]) -> Vec<T> {
    let (hw_in, hw_out, kk) = (g.h * g.w, g.ho * g.wo, g.kh * g.kw);
    let mut dw = vec![T::from_f64(0.0); g.c * kk];
    dw.par_chunks_mut(kk).enumerate().for_each(|(c, dwc)| {
        for b in 0..n {
            let p = b * g.c + c;
            let (gyp, xp) = (
                &gy[p * hw_out..(p + 1) * hw_out],
                &x[p * hw_in..(p + 1) * hw_in],
            );
            for oy in 0..g.ho {
                let gr = &gyp[oy * g.wo..(oy + 1) * g.wo];
                for i in 0..g.kh {
                    let Some(iy) = in_row(g, oy, i) else { continue };
                    let xr = &xp[iy * g.w..(iy + 1) * g.w];
                    for j in 0..g.kw {
                        let (lo, hi) = cols(g, j);
                        let mut acc = T::from_f64(0.0);
                        for ox in lo..hi {
                            acc += gr[ox] * xr[ox * g.sw + j - g.pw];
                        }
                        dwc[i * g.kw + j] += acc;
                    }
                }
            }
        }
    });
    dw
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct depthwise convolution by the definition.
    fn naive(g: &ConvGeom, n: usize, x: &[f64], w: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; n * g.c * g.ho * g.wo];
        for p in 0..n * g.c {
            let c = p % g.c;
            for oy in 0..g.ho {
                for ox in 0..g.wo {
                    let mut s = 0.0;
                    for i in 0..g.kh {
                        for j in 0..g.kw {
                            let (iy, ix) = (
                                (oy * g.sh + i) as i64 - g.ph as i64,
                                (ox * g.sw + j) as i64 - g.pw as i64,
                            );
                            if iy >= 0 && ix >= 0 && (iy as usize) < g.h && (ix as usize) < g.w {
                                s += w[c * g.kh * g.kw + i * g.kw + j]
                                    * x[p * g.h * g.w + iy as usize * g.w + ix as usize];
                            }
                        }
                    }
                    y[p * g.ho * g.wo + oy * g.wo + ox] = s;
                }
            }
        }
        y
    }

    #[test]
    fn matches_the_definition_and_the_gradients_are_its_adjoints() {
        for (h, w, k, s) in [(5, 6, 3, 1), (7, 5, 3, 2), (6, 7, 5, 2), (4, 4, 5, 1)] {
            let g = ConvGeom::new(3, h, w, k, k, s, s, k / 2, k / 2).unwrap();
            let n = 2;
            let x: Vec<f64> = (0..n * 3 * h * w)
                .map(|i| ((i * 37 % 11) as f64 - 5.0) / 7.0)
                .collect();
            let wt: Vec<f64> = (0..3 * k * k)
                .map(|i| ((i * 13 % 7) as f64 - 3.0) / 5.0)
                .collect();
            let y = forward(&g, n, &x, &wt, None);
            let want = naive(&g, n, &x, &wt);
            assert!(
                y.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12),
                "{h}x{w} k{k} s{s}"
            );
            // ⟨∂y, conv(x)⟩ = ⟨input_grad(∂y), x⟩ = ⟨weight_grad(∂y, x), w⟩ (linearity).
            let gy: Vec<f64> = (0..y.len())
                .map(|i| ((i * 7 % 5) as f64 - 2.0) / 3.0)
                .collect();
            let lhs: f64 = gy.iter().zip(&y).map(|(a, b)| a * b).sum();
            let dx = input_grad(&g, n, &gy, &wt);
            let dw = weight_grad(&g, n, &gy, &x);
            let via_x: f64 = dx.iter().zip(&x).map(|(a, b)| a * b).sum();
            let via_w: f64 = dw.iter().zip(&wt).map(|(a, b)| a * b).sum();
            assert!((lhs - via_x).abs() < 1e-9 && (lhs - via_w).abs() < 1e-9);
        }
    }
}
