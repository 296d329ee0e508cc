//! Gradient checks and reference comparisons for the custom candle ops.
#![cfg(feature = "neural")]

use actinf::generative::neural::gradcheck::{check_gradients, probe_loss};
use actinf::generative::neural::ops::{self, Conv2dParams};
use candle_core::{DType, Device, Tensor, Var};

fn var(shape: &[usize], seed: u64) -> Var {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n)
        .map(|i| ((i as f64 + 1.0) * 0.7548 + seed as f64 * 1.618).sin())
        .collect();
    Var::from_tensor(&Tensor::from_vec(v, shape, &Device::Cpu).unwrap()).unwrap()
}

fn params(s: usize, p: usize, g: usize) -> Conv2dParams {
    Conv2dParams {
        stride: (s, s),
        padding: (p, p),
        groups: g,
    }
}

#[test]
fn conv2d_forward_matches_candle() {
    for &(n, c, h, w, o, k, s, p) in &[
        (2, 3, 9, 11, 4, 3, 1, 1),
        (3, 2, 15, 20, 5, 3, 2, 1),
        (1, 4, 8, 8, 2, 1, 1, 0),
        (2, 2, 7, 6, 3, 5, 3, 2),
    ] {
        let x = var(&[n, c, h, w], 1);
        let wt = var(&[o, c, k, k], 2);
        let ours = ops::conv2d(&x, &wt, params(s, p, 1)).unwrap();
        let theirs = x.conv2d(&wt, p, s, 1, 1).unwrap();
        assert_eq!(ours.dims(), theirs.dims());
        let d = (ours - theirs)
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f64>()
            .unwrap();
        assert!(d < 1e-12, "conv {n}x{c}x{h}x{w} o{o} k{k} s{s} p{p}: {d}");
    }
}

#[test]
fn conv2d_f32_matches_f64() {
    let x = var(&[2, 3, 15, 20], 3);
    let w = var(&[4, 3, 3, 3], 4);
    let y64 = ops::conv2d(&x, &w, params(2, 1, 1)).unwrap();
    let y32 = ops::conv2d(
        &x.to_dtype(DType::F32).unwrap(),
        &w.to_dtype(DType::F32).unwrap(),
        params(2, 1, 1),
    )
    .unwrap();
    let d = (y64 - y32.to_dtype(DType::F64).unwrap())
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f64>()
        .unwrap();
    assert!(d < 1e-4, "{d}");
}

#[test]
fn conv2d_gradients_match_finite_differences() {
    // Includes the 15x20 stride-2 case that candle's own backward rejects, groups and
    // a kernel that overhangs the padded border.
    for &(n, c, h, w, o, k, s, p, g) in &[
        (2, 2, 15, 20, 3, 3, 2, 1, 1),
        (1, 2, 5, 6, 2, 3, 1, 1, 1),
        (2, 4, 6, 5, 4, 3, 2, 1, 2),
        (2, 3, 5, 5, 3, 3, 1, 1, 3),
        (1, 1, 7, 8, 2, 4, 3, 2, 1),
    ] {
        let x = var(&[n, c, h, w], 5);
        let wt = var(&[o, c / g, k, k], 6);
        let r = check_gradients(
            &[x, wt],
            |v| probe_loss(&ops::conv2d(&v[0], &v[1], params(s, p, g))?),
            1e-5,
        )
        .unwrap();
        assert!(
            r.max_rel_error < 1e-7,
            "conv n{n} c{c} {h}x{w} o{o} k{k} s{s} p{p} g{g}: {r:?}"
        );
        assert!(r.max_abs_grad.iter().all(|&m| m > 0.0));
    }
}

#[test]
fn upsample_gradients_match_finite_differences() {
    for &(h, w, oh, ow) in &[(3, 4, 6, 8), (2, 3, 5, 7), (4, 5, 4, 5)] {
        let x = var(&[2, 2, h, w], 7);
        let r = check_gradients(
            &[x],
            |v| probe_loss(&ops::upsample_nearest(&v[0], oh, ow)?),
            1e-5,
        )
        .unwrap();
        assert!(r.max_rel_error < 1e-8, "{h}x{w}->{oh}x{ow}: {r:?}");
    }
    let x = var(&[1, 1, 2, 2], 1);
    let y = ops::upsample_nearest(&x, 4, 4).unwrap();
    let candle = x.upsample_nearest2d(4, 4).unwrap();
    assert_eq!(
        y.flatten_all().unwrap().to_vec1::<f64>().unwrap(),
        candle.flatten_all().unwrap().to_vec1::<f64>().unwrap()
    );
}

#[test]
fn max_pool_gradients_match_finite_differences() {
    let x = var(&[2, 2, 6, 7], 9);
    let r = check_gradients(
        std::slice::from_ref(&x),
        |v| probe_loss(&ops::max_pool2d(&v[0], (2, 2), (2, 2))?),
        1e-6,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "{r:?}");
    let r = check_gradients(
        &[x],
        |v| probe_loss(&ops::max_pool2d(&v[0], (3, 3), (2, 2))?),
        1e-6,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "{r:?}");
}

#[test]
fn leaky_relu_softmax_layer_norm_gradients() {
    let x = var(&[3, 5], 11);
    let r = check_gradients(
        std::slice::from_ref(&x),
        |v| probe_loss(&ops::leaky_relu(&v[0], 0.1)?),
        1e-6,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-8, "leaky {r:?}");
    let r = check_gradients(
        std::slice::from_ref(&x),
        |v| probe_loss(&ops::softmax(&v[0], 1)?),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-8, "softmax {r:?}");
    let r = check_gradients(
        std::slice::from_ref(&x),
        |v| probe_loss(&ops::log_softmax(&v[0], 1)?),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-8, "log_softmax {r:?}");
    let (gm, bt) = (var(&[5], 12), var(&[5], 13));
    let r = check_gradients(
        &[x, gm, bt],
        |v| probe_loss(&ops::layer_norm(&v[0], &v[1], &v[2], 1e-5)?),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "layer_norm {r:?}");
    assert!(r.max_abs_grad.iter().all(|&m| m > 0.0));
}

#[test]
fn conv2d_bias_matches_broadcast_add_and_gradients() {
    let x = var(&[2, 3, 15, 20], 21);
    let w = var(&[4, 3, 3, 3], 22);
    let b = var(&[4], 23);
    let fused = ops::conv2d_bias(&x, &w, &b, params(2, 1, 1)).unwrap();
    let plain = ops::conv2d(&x, &w, params(2, 1, 1))
        .unwrap()
        .broadcast_add(&b.reshape((1, 4, 1, 1)).unwrap())
        .unwrap();
    let d = (fused - plain)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f64>()
        .unwrap();
    assert!(d < 1e-12, "{d}");
    let (x, w, b) = (
        var(&[2, 2, 5, 7], 24),
        var(&[3, 2, 3, 3], 25),
        var(&[3], 26),
    );
    let r = check_gradients(
        &[x, w, b],
        |v| probe_loss(&ops::conv2d_bias(&v[0], &v[1], &v[2], params(2, 1, 1))?),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "{r:?}");
    assert!(r.max_abs_grad.iter().all(|&m| m > 0.0));
}

#[test]
fn no_grad_inference_path_matches_training_path() {
    // A batch large enough for the chunked path (several chunks).
    let x = var(&[9, 3, 15, 20], 31).to_dtype(DType::F32).unwrap();
    let w = var(&[8, 3, 3, 3], 32).to_dtype(DType::F32).unwrap();
    let b = var(&[8], 33).to_dtype(DType::F32).unwrap();
    let wv = Var::from_tensor(&w).unwrap();
    let train = ops::conv2d_bias(&x, &wv, &b, params(2, 1, 1)).unwrap();
    let infer = {
        let _g = ops::no_grad();
        ops::conv2d_bias(&x, &wv, &b, params(2, 1, 1)).unwrap()
    };
    assert!(!infer.track_op());
    assert!(train.track_op());
    let d = (train - infer)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!(d < 1e-5, "{d}");
}

/// Reference LSTM step from candle matmuls and the separately written point-wise op.
fn lstm_reference(xs: &Tensor, s0: &Tensor, w: &Tensor, i: usize, h: usize) -> Tensor {
    let t = xs.dim(0).unwrap();
    let w_ih = w.narrow(1, 0, i).unwrap().contiguous().unwrap();
    let w_hh = w.narrow(1, i, h).unwrap().contiguous().unwrap();
    let b = w
        .narrow(1, i + h, 1)
        .unwrap()
        .squeeze(1)
        .unwrap()
        .unsqueeze(0)
        .unwrap();
    let (mut hh, mut cc) = (
        s0.narrow(1, 0, h).unwrap().contiguous().unwrap(),
        s0.narrow(1, h, h).unwrap().contiguous().unwrap(),
    );
    let mut outs = vec![];
    for k in 0..t {
        let x = xs.get(k).unwrap();
        let a = (x.matmul(&w_ih.t().unwrap()).unwrap() + hh.matmul(&w_hh.t().unwrap()).unwrap())
            .unwrap()
            .broadcast_add(&b)
            .unwrap();
        let hc = ops::lstm_pointwise(&a, &cc).unwrap();
        hh = hc.narrow(1, 0, h).unwrap().contiguous().unwrap();
        cc = hc.narrow(1, h, h).unwrap().contiguous().unwrap();
        outs.push(hc);
    }
    Tensor::stack(&outs, 0).unwrap()
}

#[test]
fn lstm_sequence_matches_reference_and_gradients() {
    let (t, b, i, h) = (3, 2, 3, 4);
    let xs = var(&[t, b, i], 41);
    let s0 = var(&[b, 2 * h], 42);
    let w = var(&[4 * h, i + h + 1], 43);
    let fused = ops::lstm_sequence(&xs, &s0, &w).unwrap();
    let reference = lstm_reference(&xs, &s0, &w, i, h);
    let d = (fused - reference)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f64>()
        .unwrap();
    assert!(d < 1e-12, "{d}");
    let r = check_gradients(
        &[xs.clone(), s0.clone(), w.clone()],
        |v| probe_loss(&ops::lstm_sequence(&v[0], &v[1], &v[2])?),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "fused {r:?}");
    assert!(r.max_abs_grad.iter().all(|&m| m > 0.0));
    let r = check_gradients(
        &[xs, s0, w],
        |v| probe_loss(&lstm_reference(&v[0], &v[1], &v[2], i, h)),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-7, "pointwise {r:?}");
}
