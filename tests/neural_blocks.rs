//! Forward values of the transposed convolution, the GRU cell and batch normalisation
//! against hand-computed cases, brute-force references and closed forms; buffers in bundles.
#![cfg(feature = "neural")]

use actinf::generative::neural::bundle::{BundleTensors, write_bundle};
use actinf::generative::neural::layers::*;
use actinf::generative::neural::ops::{
    Conv2dParams, ConvTranspose2dParams, conv_transpose2d, conv2d,
};
use actinf::generative::neural::params::{ParamStore, is_buffer};
use actinf::generative::neural::train::{AdamW, AdamWConfig};
use candle_core::{DType, Device, Module, ModuleT, Tensor};

fn data(shape: &[usize], seed: u64) -> Tensor {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n)
        .map(|i| ((i as f64 + 1.0) * 0.6180 + seed as f64 * 2.414).sin())
        .collect();
    Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
}

fn flat(t: &Tensor) -> Vec<f64> {
    t.flatten_all().unwrap().to_vec1::<f64>().unwrap()
}

fn dot(a: &Tensor, b: &Tensor) -> f64 {
    flat(a).iter().zip(flat(b)).map(|(x, y)| x * y).sum()
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y}");
    }
}

fn params1(stride: usize, padding: usize, output_padding: usize) -> ConvTranspose2dParams {
    ConvTranspose2dParams {
        stride: (stride, stride),
        padding: (padding, padding),
        output_padding: (output_padding, output_padding),
        groups: 1,
    }
}

#[test]
fn conv_transpose_hand_computed() {
    // One row: x = [1, 2], w = [1, 10, 100], stride 2 stamps w at columns 0 and 2.
    let x = Tensor::new(&[1f64, 2.], &Device::Cpu)
        .unwrap()
        .reshape((1, 1, 1, 2))
        .unwrap();
    let w = Tensor::new(&[1f64, 10., 100.], &Device::Cpu)
        .unwrap()
        .reshape((1, 1, 1, 3))
        .unwrap();
    let p = |pad, op| ConvTranspose2dParams {
        stride: (1, 2),
        padding: (0, pad),
        output_padding: (0, op),
        groups: 1,
    };
    let y = |pad, op| flat(&conv_transpose2d(&x, &w, p(pad, op)).unwrap());
    assert_eq!(y(0, 0), [1., 10., 102., 20., 200.]);
    assert_eq!(y(1, 0), [10., 102., 20.]);
    assert_eq!(y(1, 1), [10., 102., 20., 200.]);
    // Two input channels into two output channels, 1x1 kernel: y_o = Σ_c w[c, o] x_c.
    let x2 = Tensor::new(&[3f64, -1.], &Device::Cpu)
        .unwrap()
        .reshape((1, 2, 1, 1))
        .unwrap();
    let w2 = Tensor::new(&[1f64, 2., 10., 20.], &Device::Cpu)
        .unwrap()
        .reshape((2, 2, 1, 1))
        .unwrap();
    let y2 = conv_transpose2d(&x2, &w2, params1(1, 0, 0)).unwrap();
    assert_eq!(flat(&y2), [3. - 10., 6. - 20.]);
    // Bad geometry is an error, not a panic.
    assert!(conv_transpose2d(&x, &w, p(0, 2)).is_err());
    assert!(conv_transpose2d(&x2, &w, params1(1, 0, 0)).is_err());
}

/// `y[n, g·og + o, iy·s − p + i, ix·s − p + j] += x[n, c, iy, ix] · w[c, o, i, j]` for the
/// input channels `c` of group `g`.
fn scatter_reference(x: &Tensor, w: &Tensor, p: ConvTranspose2dParams) -> Vec<f64> {
    let (n, ci, h, wd) = x.dims4().unwrap();
    let (_, og, kh, kw) = w.dims4().unwrap();
    let (g, (s, sw), (pad, pw)) = (p.groups, p.stride, p.padding);
    let co = og * g;
    let ho = (h - 1) * s + kh + p.output_padding.0 - 2 * pad;
    let wo = (wd - 1) * sw + kw + p.output_padding.1 - 2 * pw;
    let (xv, wv) = (flat(x), flat(w));
    let mut y = vec![0.0; n * co * ho * wo];
    for b in 0..n {
        for c in 0..ci {
            let gi = c / (ci / g);
            for (iy, ix, o, i, j) in itertools(h, wd, og, kh, kw) {
                let oy = (iy * s + i) as i64 - pad as i64;
                let ox = (ix * sw + j) as i64 - pw as i64;
                if oy < 0 || ox < 0 || oy >= ho as i64 || ox >= wo as i64 {
                    continue;
                }
                let oc = gi * og + o;
                y[((b * co + oc) * ho + oy as usize) * wo + ox as usize] +=
                    xv[((b * ci + c) * h + iy) * wd + ix] * wv[((c * og + o) * kh + i) * kw + j];
            }
        }
    }
    y
}

/// All `(iy, ix, o, i, j)` in row-major order.
fn itertools(
    h: usize,
    w: usize,
    o: usize,
    kh: usize,
    kw: usize,
) -> impl Iterator<Item = (usize, usize, usize, usize, usize)> {
    (0..h * w * o * kh * kw).map(move |q| {
        let (j, q) = (q % kw, q / kw);
        let (i, q) = (q % kh, q / kh);
        let (oc, q) = (q % o, q / o);
        (q / w, q % w, oc, i, j)
    })
}

#[test]
fn conv_transpose_matches_scatter_and_is_the_adjoint_of_conv2d() {
    // (C_in, C_out, k, stride, padding, output padding, groups, H, W)
    for (ci, co, k, s, p, op, g, h, w) in [
        (2, 3, 3, 1, 1, 0, 1, 4, 5),
        (3, 2, 4, 2, 1, 0, 1, 3, 3),
        (2, 2, 3, 2, 1, 1, 1, 4, 3),
        (4, 2, 3, 3, 0, 2, 2, 2, 3),
        (3, 3, 3, 2, 1, 1, 3, 3, 4),
        (2, 4, 5, 2, 2, 1, 2, 3, 2),
    ] {
        let tp = ConvTranspose2dParams {
            groups: g,
            ..params1(s, p, op)
        };
        let x = data(&[2, ci, h, w], 1);
        let wt = data(&[ci, co / g, k, k], 2);
        let y = conv_transpose2d(&x, &wt, tp).unwrap();
        let what = format!("{tp:?} k{k} {h}x{w}");
        close(&flat(&y), &scatter_reference(&x, &wt, tp), 1e-12, &what);
        // ⟨conv2d(u, w), x⟩ = ⟨u, conv_transpose2d(x, w)⟩ with u shaped like the output.
        let u = data(y.dims(), 3);
        let cp = Conv2dParams {
            stride: (s, s),
            padding: (p, p),
            groups: g,
        };
        let ku = conv2d(&u, &wt, cp).unwrap();
        assert_eq!(ku.dims(), x.dims(), "{what}");
        let (lhs, rhs) = (dot(&ku, &x), dot(&u, &y));
        assert!((lhs - rhs).abs() < 1e-9 * lhs.abs().max(1.0), "{what}");
    }
}

#[test]
fn conv_transpose_layer_decoder_shapes_and_bias() {
    let s = ParamStore::new(3);
    let vb = s.var_builder(DType::F64);
    let mut h = data(&[2, 8, 8, 8], 4);
    for (k, (ci, co)) in [(8, 4), (4, 2), (2, 1)].into_iter().enumerate() {
        let cfg = ConvTranspose2dConfig::new(ci, co, 4, 2);
        assert_eq!(cfg.output_hw(8 << k, 8 << k), (16 << k, 16 << k));
        let l = ConvTranspose2d::new(&cfg, vb.pp(format!("up{k}"))).unwrap();
        let y = l.forward(&h).unwrap();
        assert_eq!(y.dims(), &[2, co, 16 << k, 16 << k]);
        // y − bias is the bias-free op.
        let b = s.var_map().data().lock().unwrap()[&format!("up{k}.bias")]
            .as_tensor()
            .clone();
        let bare = conv_transpose2d(&h, l.weight(), params1(2, 1, 0)).unwrap();
        let want = bare
            .broadcast_add(&b.reshape((1, co, 1, 1)).unwrap())
            .unwrap();
        close(&flat(&y), &flat(&want), 1e-12, "bias");
        h = y;
    }
    let bad = ConvTranspose2dConfig {
        output_padding: 2,
        ..ConvTranspose2dConfig::new(2, 2, 4, 2)
    };
    assert!(ConvTranspose2d::new(&bad, vb.pp("bad")).is_err());
}

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// PyTorch's `GRUCell` on plain vectors: one row of `x` `(I)` and `h` `(H)`.
fn gru_reference(s: &ParamStore, x: &[f64], h: &[f64]) -> Vec<f64> {
    let v = |n: &str| flat(s.var_map().data().lock().unwrap()[n].as_tensor());
    let (wi, wh, bi, bh) = (
        v("gru.weight_ih"),
        v("gru.weight_hh"),
        v("gru.bias_ih"),
        v("gru.bias_hh"),
    );
    let nh = h.len();
    let lin = |w: &[f64], b: &[f64], u: &[f64], row: usize| -> f64 {
        b[row]
            + (0..u.len())
                .map(|k| w[row * u.len() + k] * u[k])
                .sum::<f64>()
    };
    (0..nh)
        .map(|j| {
            let r = sig(lin(&wi, &bi, x, j) + lin(&wh, &bh, h, j));
            let z = sig(lin(&wi, &bi, x, nh + j) + lin(&wh, &bh, h, nh + j));
            let n = (lin(&wi, &bi, x, 2 * nh + j) + r * lin(&wh, &bh, h, 2 * nh + j)).tanh();
            (1.0 - z) * n + z * h[j]
        })
        .collect()
}

#[test]
fn gru_cell_matches_a_scalar_reference() {
    let s = ParamStore::new(5);
    let (i, hd, b, t) = (3, 4, 2, 3);
    let cell = GruCell::new(
        &GruConfig {
            input: i,
            hidden: hd,
        },
        s.var_builder(DType::F64).pp("gru"),
    )
    .unwrap();
    let xs = (data(&[t, b, i], 6) * 1.5).unwrap();
    let h0 = data(&[b, hd], 7);
    let (hs, last) = cell.sequence(&xs, &h0).unwrap();
    assert_eq!(hs.dims(), &[t, b, hd]);
    let xv = flat(&xs);
    for r in 0..b {
        let mut h = flat(&h0)[r * hd..(r + 1) * hd].to_vec();
        for step in 0..t {
            h = gru_reference(&s, &xv[(step * b + r) * i..(step * b + r + 1) * i], &h);
            let got = flat(&hs.get(step).unwrap().get(r).unwrap());
            close(&got, &h, 1e-12, &format!("row {r} step {step}"));
        }
        close(&flat(&last.get(r).unwrap()), &h, 1e-12, "last");
    }
    // Step by step equals the sequence.
    let mut h = h0.clone();
    for step in 0..t {
        h = cell.step(&xs.get(step).unwrap(), &h).unwrap();
    }
    close(&flat(&h), &flat(&last), 1e-12, "step vs sequence");
    assert!(cell.step(&data(&[b, i + 1], 8), &h0).is_err());
    assert!(
        cell.step(&data(&[b, i], 8), &data(&[b, hd + 1], 9))
            .is_err()
    );
    let names = s.names();
    assert_eq!(
        names,
        [
            "gru.bias_hh",
            "gru.bias_ih",
            "gru.weight_hh",
            "gru.weight_ih"
        ]
    );
}

/// Per-channel mean and biased variance of `(N, C, H, W)` values, by loops.
fn channel_moments(x: &Tensor) -> (Vec<f64>, Vec<f64>) {
    let (n, c, h, w) = x.dims4().unwrap();
    let v = flat(x);
    let m = (n * h * w) as f64;
    let vals =
        |ch: usize| (0..n).flat_map(move |b| (0..h * w).map(move |q| ((b * c + ch) * h * w) + q));
    let mean: Vec<f64> = (0..c)
        .map(|ch| vals(ch).map(|q| v[q]).sum::<f64>() / m)
        .collect();
    let var = (0..c)
        .map(|ch| vals(ch).map(|q| (v[q] - mean[ch]).powi(2)).sum::<f64>() / m)
        .collect();
    (mean, var)
}

#[test]
fn batch_norm_train_eval_and_running_statistics() {
    let s = ParamStore::new(9);
    let bn = BatchNorm2d::with_defaults(3, s.var_builder(DType::F64).pp("bn")).unwrap();
    let x = ((data(&[2, 3, 4, 5], 10) * 3.0).unwrap() + 1.0).unwrap();
    let (mean, var) = channel_moments(&x);
    // Train mode (γ = 1, β = 0): each channel has mean 0 and variance σ²/(σ² + ε).
    let y = bn.forward_t(&x, true).unwrap();
    let (ym, yv) = channel_moments(&y);
    let want: Vec<f64> = var.iter().map(|v| v / (v + 1e-5)).collect();
    close(&ym, &[0.0; 3], 1e-12, "train mean");
    close(&yv, &want, 1e-12, "train var");
    // Running statistics: momentum 0.1 from (0, 1), unbiased variance (M = 40).
    let rm: Vec<f64> = mean.iter().map(|m| 0.1 * m).collect();
    let rv: Vec<f64> = var.iter().map(|v| 0.9 + 0.1 * v * 40.0 / 39.0).collect();
    close(&flat(&bn.running_mean()), &rm, 1e-12, "running mean");
    close(&flat(&bn.running_var()), &rv, 1e-12, "running var");
    // Eval mode uses them and leaves them alone.
    let stats = flat(&bn.running_mean());
    let ye = flat(&bn.forward_t(&x, false).unwrap());
    let (_, c, h, w) = x.dims4().unwrap();
    let xv = flat(&x);
    for (q, (got, xq)) in ye.iter().zip(&xv).enumerate() {
        let ch = (q / (h * w)) % c;
        let want = (xq - rm[ch]) / (rv[ch] + 1e-5).sqrt();
        assert!((got - want).abs() < 1e-12, "eval {q}");
    }
    close(&flat(&bn.running_mean()), &stats, 0.0, "eval keeps stats");
    // One value per channel cannot be trained on; bad configurations are errors.
    assert!(bn.forward_t(&data(&[1, 3, 1, 1], 11), true).is_err());
    assert!(BatchNorm2d::new(3, 0.0, 0.1, s.var_builder(DType::F64).pp("b")).is_err());
    assert!(BatchNorm2d::new(0, 1e-5, 0.1, s.var_builder(DType::F64).pp("c")).is_err());
}

#[test]
fn buffers_are_saved_and_loaded_but_never_trained() {
    let make = |seed| {
        let s = ParamStore::new(seed);
        let cfg = BasicBlockConfig {
            in_channels: 2,
            out_channels: 3,
            stride: 2,
            norm: BlockNorm::Batch,
        };
        let b = BasicBlock::new(&cfg, s.var_builder(DType::F32).pp("block")).unwrap();
        (s, b)
    };
    let (s, block) = make(12);
    let buffers: Vec<String> = s.buffers().into_iter().map(|(n, _)| n).collect();
    assert_eq!(buffers.len(), 6, "{buffers:?}");
    assert!(buffers.iter().all(|n| is_buffer(n)));
    assert!(buffers.contains(&"block.down.norm.running_var".to_string()));
    assert_eq!(
        s.trainable_vars().len() + buffers.len(),
        s.named_vars().len()
    );
    // A training step moves the parameters and the statistics, not through the optimiser.
    let mut opt = AdamW::new(s.named_vars(), AdamWConfig::default());
    let x = data(&[4, 2, 6, 5], 13).to_dtype(DType::F32).unwrap();
    let before = |name: &str| {
        s.var_map().data().lock().unwrap()[name]
            .as_tensor()
            .to_dtype(DType::F64)
            .unwrap()
    };
    let loss = block.forward_t(&x, true).unwrap().sqr().unwrap();
    let g = loss.mean_all().unwrap().backward().unwrap();
    for (name, v) in s.buffers() {
        assert!(g.get(&v).is_none(), "{name} got a gradient");
    }
    let stats = flat(&before("block.norm1.running_mean"));
    opt.step(&g, 1e-2, None).unwrap();
    close(
        &flat(&before("block.norm1.running_mean")),
        &stats,
        0.0,
        "AdamW leaves buffers",
    );
    assert!(
        stats.iter().any(|v| *v != 0.0),
        "train mode updated nothing"
    );
    // Bundles carry them.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("block.safetensors");
    write_bundle(&s, "meta/block_config", &1u8, &path).unwrap();
    let (s2, block2) = make(99);
    let bytes = std::fs::read(&path).unwrap();
    BundleTensors::parse(&bytes, "block", "block")
        .unwrap()
        .load_into(&s2)
        .unwrap();
    let y1 = block
        .forward_t(&x, false)
        .unwrap()
        .to_dtype(DType::F64)
        .unwrap();
    let y2 = block2
        .forward_t(&x, false)
        .unwrap()
        .to_dtype(DType::F64)
        .unwrap();
    close(&flat(&y1), &flat(&y2), 0.0, "eval after load");
}
