//! Every building block against central finite differences in f64, and a check that every
//! trainable variable receives a non-zero gradient (buffers such as batch normalisation's
//! running statistics are not trained and are left out).
#![cfg(feature = "neural")]

use actinf::generative::neural::gradcheck::{check_gradients, probe_loss};
use actinf::generative::neural::layers::*;
use actinf::generative::neural::params::ParamStore;
use candle_core::{DType, Device, Module, ModuleT, Tensor, Var};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn input(shape: &[usize], seed: u64) -> Var {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n)
        .map(|i| ((i as f64 + 1.0) * 0.7548 + seed as f64 * 1.618).sin())
        .collect();
    Var::from_tensor(&Tensor::from_vec(v, shape, &Device::Cpu).unwrap()).unwrap()
}

/// Checks the gradient of `probe_loss(f(x))` w.r.t. `x` and every trainable variable in
/// `store`.
fn check<F>(what: &str, store: &ParamStore, x: Var, f: F, tol: f64)
where
    F: Fn(&Tensor) -> candle_core::Result<Tensor>,
{
    let named = store.trainable_vars();
    assert!(!named.is_empty(), "{what}: no variables");
    let mut vars = vec![x];
    vars.extend(named.iter().map(|(_, v)| v.clone()));
    let r = check_gradients(&vars, |v| probe_loss(&f(v[0].as_tensor())?), 1e-5).unwrap();
    assert!(r.max_rel_error < tol, "{what}: {r:?}");
    for (i, m) in r.max_abs_grad.iter().enumerate().skip(1) {
        assert!(
            *m > 0.0,
            "{what}: variable {} got no gradient",
            named[i - 1].0
        );
    }
    assert!(r.max_abs_grad[0] > 0.0, "{what}: input got no gradient");
}

fn vb(store: &ParamStore) -> candle_nn::VarBuilder<'static> {
    store.var_builder(DType::F64)
}

#[test]
fn conv_blocks() {
    for act in [
        Activation::LeakyRelu(0.1),
        Activation::Silu,
        Activation::Tanh,
        Activation::Sigmoid,
    ] {
        let s = ParamStore::new(1);
        let cfg = ConvBlockConfig {
            conv: Conv2dConfig::new(2, 3, 3, 2),
            activation: act,
        };
        let b = ConvBlock::new(&cfg, vb(&s).pp("b")).unwrap();
        check(
            &format!("ConvBlock {act:?}"),
            &s,
            input(&[2, 2, 7, 6], 1),
            |x| b.forward(x),
            1e-6,
        );
    }
}

#[test]
fn encoder_and_decoder() {
    let s = ParamStore::new(2);
    let cfg = ConvEncoderConfig {
        in_channels: 1,
        channels: vec![2, 3],
        strides: vec![2, 1],
        kernel: 3,
        activation: Activation::LeakyRelu(0.01),
    };
    assert_eq!(cfg.output_shape(7, 6), (3, 4, 3));
    let e = ConvEncoder::new(&cfg, vb(&s).pp("enc")).unwrap();
    check(
        "ConvEncoder",
        &s,
        input(&[2, 1, 7, 6], 2),
        |x| e.forward(x),
        1e-6,
    );

    let s = ParamStore::new(3);
    let cfg = UpsampleDecoderConfig {
        latent_dim: 3,
        base: (2, 2, 3),
        layers: vec![
            DecoderLayer::Conv(2),
            DecoderLayer::Upsample(2),
            DecoderLayer::Conv(2),
        ],
        out_channels: 1,
        kernel: 3,
        activation: Activation::LeakyRelu(0.01),
        output_activation: Activation::Sigmoid,
    };
    assert_eq!(cfg.output_shape(), (1, 4, 6));
    let d = UpsampleDecoder::new(&cfg, vb(&s).pp("dec")).unwrap();
    check(
        "UpsampleDecoder",
        &s,
        input(&[2, 3], 3),
        |z| d.forward(z),
        1e-6,
    );
    // The paper preset maps a 15x20 base to the 240x320 images of paper 003.
    assert_eq!(
        UpsampleDecoderConfig::paper_003(32, (15, 20), 3).output_shape(),
        (3, 240, 320)
    );
    assert_eq!(
        ConvEncoderConfig::paper_003(3).output_shape(240, 320),
        (256, 15, 20)
    );
}

#[test]
fn lstm_cell_two_steps() {
    let s = ParamStore::new(4);
    let cell = LstmCell::new(
        &LstmConfig {
            input: 3,
            hidden: 4,
        },
        vb(&s).pp("lstm"),
    )
    .unwrap();
    check(
        "LstmCell",
        &s,
        input(&[2, 3], 4),
        |x| {
            let s0 = cell.zero_state(2, DType::F64)?;
            let s1 = cell.step(x, &s0)?;
            let s2 = cell.step(&(x * 0.5)?, &s1)?;
            Tensor::cat(&[&s2.h, &s2.c], 1)
        },
        1e-6,
    );
}

#[test]
fn gaussian_head_rsample_kl_ln_prob() {
    let s = ParamStore::new(5);
    let head = GaussianHead::new(
        &GaussianHeadConfig {
            input: 3,
            dim: 2,
            log_var_bound: 5.0,
        },
        vb(&s).pp("g"),
    )
    .unwrap();
    check(
        "GaussianHead rsample",
        &s,
        input(&[2, 3], 5),
        |x| {
            // Same noise on every evaluation: reseed inside.
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            head.params(x)?.rsample(&mut rng)
        },
        1e-6,
    );
    check(
        "GaussianHead kl + ln_prob",
        &s,
        input(&[2, 3], 6),
        |x| {
            let q = head.params(x)?;
            let p = head.params(&(x * -0.7)?)?;
            let target = Tensor::new(&[[0.3f64, -0.2], [1.0, 0.5]], &Device::Cpu)?;
            Tensor::cat(&[q.kl(&p)?, q.kl_standard()?, q.ln_prob(&target)?], 0)
        },
        1e-6,
    );
}

#[test]
fn gaussian_closed_forms_and_seeded_sampling() {
    let mean = Tensor::new(&[[1.0f64, -2.0]], &Device::Cpu).unwrap();
    let log_var = Tensor::new(&[[0.5f64, -1.0]], &Device::Cpu).unwrap();
    let q = GaussianParams { mean, log_var };
    // KL(q || N(0,1)) = 0.5 Σ (σ² + μ² − 1 − ln σ²)
    let want: f64 = 0.5 * ((0.5f64.exp() + 1.0 - 1.0 - 0.5) + ((-1.0f64).exp() + 4.0 - 1.0 + 1.0));
    let got = q.kl_standard().unwrap().to_vec1::<f64>().unwrap()[0];
    assert!((got - want).abs() < 1e-12);
    let zero = GaussianParams {
        mean: q.mean.zeros_like().unwrap(),
        log_var: q.log_var.zeros_like().unwrap(),
    };
    let got2 = q.kl(&zero).unwrap().to_vec1::<f64>().unwrap()[0];
    assert!((got2 - want).abs() < 1e-12);
    let a = q
        .rsample(&mut ChaCha8Rng::seed_from_u64(1))
        .unwrap()
        .to_vec2::<f64>()
        .unwrap();
    let b = q
        .rsample(&mut ChaCha8Rng::seed_from_u64(1))
        .unwrap()
        .to_vec2::<f64>()
        .unwrap();
    let c = q
        .rsample(&mut ChaCha8Rng::seed_from_u64(2))
        .unwrap()
        .to_vec2::<f64>()
        .unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn layer_norm_module() {
    let s = ParamStore::new(6);
    let ln = LayerNorm::new(5, 1e-5, vb(&s).pp("ln")).unwrap();
    // Perturb gamma/beta away from 1/0 so their gradients are generic.
    for (i, (_, v)) in s.named_vars().iter().enumerate() {
        v.set(&(v.as_tensor() + input(&[5], 20 + i as u64).as_tensor() * 0.3).unwrap())
            .unwrap();
    }
    check("LayerNorm", &s, input(&[3, 5], 7), |x| ln.forward(x), 1e-6);
}

#[test]
fn multi_head_cross_attention() {
    let s = ParamStore::new(7);
    let att = MultiHeadAttention::new(
        &AttentionConfig {
            dim: 4,
            context_dim: 3,
            heads: 2,
        },
        vb(&s).pp("att"),
    )
    .unwrap();
    let ctx = input(&[2, 5, 3], 8);
    check(
        "MultiHeadAttention",
        &s,
        input(&[2, 3, 4], 9),
        |x| Ok(att.attend(x, ctx.as_tensor(), None)?.0),
        1e-6,
    );
    let (_, w) = att
        .attend(input(&[2, 3, 4], 9).as_tensor(), ctx.as_tensor(), None)
        .unwrap();
    let rows = w
        .sum(3)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f64>()
        .unwrap();
    assert!(rows.iter().all(|r| (r - 1.0).abs() < 1e-12));
    let s2 = ParamStore::new(8);
    let selfatt = MultiHeadAttention::new(
        &AttentionConfig {
            dim: 4,
            context_dim: 4,
            heads: 2,
        },
        vb(&s2).pp("sa"),
    )
    .unwrap();
    check(
        "MultiHeadAttention self",
        &s2,
        input(&[1, 3, 4], 10),
        |x| selfatt.forward(x),
        1e-6,
    );
}

#[test]
fn graph_conv_and_normalised_adjacency() {
    // Path graph 0-1-2: degrees with self loops 2, 3, 2.
    let a = Tensor::new(&[[0f64, 1., 0.], [1., 0., 1.], [0., 1., 0.]], &Device::Cpu).unwrap();
    let n = normalized_adjacency(&a, true)
        .unwrap()
        .to_vec2::<f64>()
        .unwrap();
    let d = [2f64, 3., 2.];
    let ahat = [[1f64, 1., 0.], [1., 1., 1.], [0., 1., 1.]];
    for i in 0..3 {
        for j in 0..3 {
            assert!((n[i][j] - ahat[i][j] / (d[i] * d[j]).sqrt()).abs() < 1e-12);
        }
    }
    let s = ParamStore::new(9);
    let gc = GraphConv::new(2, 3, vb(&s).pp("gc")).unwrap();
    let an = normalized_adjacency(&a, true).unwrap();
    check(
        "GraphConv",
        &s,
        input(&[3, 2], 11),
        |x| gc.forward(x, &an),
        1e-6,
    );
}

#[test]
fn cbam_and_mbconv() {
    let s = ParamStore::new(10);
    let cbam = Cbam::new(
        &CbamConfig {
            channels: 4,
            reduction: 2,
            spatial_kernel: 3,
        },
        vb(&s).pp("cbam"),
    )
    .unwrap();
    check(
        "Cbam",
        &s,
        input(&[2, 4, 5, 4], 12),
        |x| cbam.forward(x),
        1e-6,
    );

    for (stride, cin, cout, norm_groups) in [(1, 3, 3, 0), (2, 3, 4, 0), (1, 4, 4, 2)] {
        let s = ParamStore::new(11);
        let cfg = MbConvConfig {
            in_channels: cin,
            out_channels: cout,
            expand: 2,
            kernel: 3,
            stride,
            se_ratio: 0.5,
            norm_groups,
        };
        let m = MbConv::new(&cfg, vb(&s).pp("mb")).unwrap();
        check(
            &format!("MbConv s{stride} groups {norm_groups}"),
            &s,
            input(&[2, cin, 5, 6], 13),
            |x| m.forward(x),
            1e-6,
        );
    }
}

#[test]
fn group_norm_and_basic_block() {
    let s = ParamStore::new(14);
    let gn = GroupNorm::new(4, 2, 1e-5, vb(&s).pp("gn")).unwrap();
    for (i, (_, v)) in s.named_vars().iter().enumerate() {
        v.set(&(v.as_tensor() + input(&[4], 30 + i as u64).as_tensor() * 0.3).unwrap())
            .unwrap();
    }
    check(
        "GroupNorm",
        &s,
        input(&[2, 4, 3, 3], 15),
        |x| gn.forward(x),
        1e-6,
    );

    // Closed form at γ = 1, β = 0: each (sample, group) has mean 0 and variance 1 − ε/(σ²+ε).
    let s = ParamStore::new(15);
    let gn = GroupNorm::new(6, 3, 1e-5, vb(&s).pp("gn")).unwrap();
    let y = gn.forward(input(&[2, 6, 4, 5], 16).as_tensor()).unwrap();
    let g = y.reshape((2, 3, 40)).unwrap();
    let mean = g
        .mean_keepdim(2)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f64>()
        .unwrap();
    let var = g
        .sqr()
        .unwrap()
        .mean_keepdim(2)
        .unwrap()
        .flatten_all()
        .unwrap();
    for (m, v) in mean.iter().zip(var.to_vec1::<f64>().unwrap()) {
        assert!(
            m.abs() < 1e-12 && (v - 1.0).abs() < 1e-3,
            "mean {m} var {v}"
        );
    }
    assert!(GroupNorm::new(6, 4, 1e-5, vb(&s).pp("bad")).is_err());

    for (stride, cin, cout) in [(1, 3, 3), (2, 3, 4)] {
        let s = ParamStore::new(16);
        let cfg = BasicBlockConfig {
            in_channels: cin,
            out_channels: cout,
            stride,
            norm: BlockNorm::Group(2),
        };
        let b = BasicBlock::new(&cfg, vb(&s).pp("block")).unwrap();
        check(
            &format!("BasicBlock s{stride} {cin}->{cout}"),
            &s,
            input(&[2, cin, 5, 6], 17),
            |x| b.forward_t(x, true),
            1e-6,
        );
    }
    assert_eq!(norm_groups_for(6, 4), 3);
    assert_eq!(norm_groups_for(7, 4), 1);
}

/// Moves every trainable variable of `store` off its initial value (γ = 1, β = 0 would hide
/// errors in their gradients).
fn perturb(store: &ParamStore, seed: u64) {
    for (i, (_, v)) in store.trainable_vars().iter().enumerate() {
        let d = input(v.dims(), seed + i as u64);
        v.set(&(v.as_tensor() + (d.as_tensor() * 0.3).unwrap()).unwrap())
            .unwrap();
    }
}

#[test]
fn conv_transpose_layers() {
    // (C_in, C_out, k, stride, padding, output padding, groups, bias)
    for (ci, co, k, st, p, op, g, bias) in [
        (2, 3, 3, 1, 1, 0, 1, true),
        (3, 2, 4, 2, 1, 0, 1, true),
        (2, 2, 3, 2, 1, 1, 1, false),
        (4, 2, 3, 3, 0, 2, 2, true),
        (3, 3, 3, 2, 1, 1, 3, true),
    ] {
        let s = ParamStore::new(40);
        let cfg = ConvTranspose2dConfig {
            in_channels: ci,
            out_channels: co,
            kernel: k,
            stride: st,
            padding: p,
            output_padding: op,
            groups: g,
            bias,
        };
        let l = ConvTranspose2d::new(&cfg, vb(&s).pp("up")).unwrap();
        check(
            &format!("ConvTranspose2d {cfg:?}"),
            &s,
            input(&[2, ci, 3, 4], 41),
            |x| l.forward(x),
            1e-6,
        );
    }
}

#[test]
fn gru_cell_steps_and_sequence() {
    let s = ParamStore::new(42);
    let cell = GruCell::new(
        &GruConfig {
            input: 3,
            hidden: 4,
        },
        vb(&s).pp("gru"),
    )
    .unwrap();
    let h0 = input(&[2, 4], 43);
    check(
        "GruCell step",
        &s,
        input(&[2, 3], 44),
        |x| {
            let h1 = cell.step(x, h0.as_tensor())?;
            cell.step(&(x * 0.5)?, &h1)
        },
        1e-6,
    );
    check(
        "GruCell sequence",
        &s,
        input(&[3, 2, 3], 45),
        |xs| Ok(cell.sequence(xs, h0.as_tensor())?.0),
        1e-6,
    );
    // The state's gradient too.
    let xs = input(&[3, 2, 3], 46);
    let r = check_gradients(
        std::slice::from_ref(&h0),
        |v| probe_loss(&cell.sequence(xs.as_tensor(), v[0].as_tensor())?.1),
        1e-5,
    )
    .unwrap();
    assert!(r.max_rel_error < 1e-6 && r.max_abs_grad[0] > 0.0, "{r:?}");
}

#[test]
fn batch_norm_train_and_eval() {
    let s = ParamStore::new(47);
    let bn = BatchNorm2d::with_defaults(3, vb(&s).pp("bn")).unwrap();
    perturb(&s, 48);
    check(
        "BatchNorm2d train",
        &s,
        input(&[2, 3, 3, 2], 49),
        |x| bn.forward_t(x, true),
        1e-6,
    );
    // Running statistics away from (0, 1), then the evaluation mode.
    for k in 0..3 {
        bn.forward_t(
            &(input(&[2, 3, 3, 2], 50 + k).as_tensor() * 2.0).unwrap(),
            true,
        )
        .unwrap();
    }
    check(
        "BatchNorm2d eval",
        &s,
        input(&[2, 3, 3, 2], 53),
        |x| bn.forward_t(x, false),
        1e-6,
    );
}

#[test]
fn batch_normalised_basic_block() {
    for (stride, cin, cout) in [(1, 3, 3), (2, 3, 4)] {
        let s = ParamStore::new(54);
        let cfg = BasicBlockConfig {
            in_channels: cin,
            out_channels: cout,
            stride,
            norm: BlockNorm::Batch,
        };
        let b = BasicBlock::new(&cfg, vb(&s).pp("block")).unwrap();
        perturb(&s, 55);
        let x = input(&[2, cin, 5, 6], 56);
        check(
            &format!("BN BasicBlock train s{stride} {cin}->{cout}"),
            &s,
            x.clone(),
            |x| b.forward_t(x, true),
            1e-6,
        );
        check(
            &format!("BN BasicBlock eval s{stride} {cin}->{cout}"),
            &s,
            x,
            |x| b.forward_t(x, false),
            1e-6,
        );
    }
}

#[test]
fn param_store_is_reproducible_and_order_independent() {
    let a = ParamStore::new(42);
    let b = ParamStore::new(42);
    let _ = ConvEncoder::new(
        &ConvEncoderConfig::paper_003(3),
        a.var_builder(DType::F32).pp("enc"),
    )
    .unwrap();
    // Create b's variables in a different order: decoder first.
    let _ = UpsampleDecoder::new(
        &UpsampleDecoderConfig::paper_003(8, (2, 2), 3),
        b.var_builder(DType::F32).pp("dec"),
    )
    .unwrap();
    let _ = ConvEncoder::new(
        &ConvEncoderConfig::paper_003(3),
        b.var_builder(DType::F32).pp("enc"),
    )
    .unwrap();
    let bm: std::collections::HashMap<_, _> = b.named_vars().into_iter().collect();
    for (k, v) in a.named_vars() {
        let w = &bm[&k];
        let d = (v.as_tensor() - w.as_tensor())
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert_eq!(d, 0.0, "{k}");
    }
    let c = ParamStore::new(43);
    let _ = ConvEncoder::new(
        &ConvEncoderConfig::paper_003(3),
        c.var_builder(DType::F32).pp("enc"),
    )
    .unwrap();
    let (ka, va) = &a.named_vars()[0];
    let (kc, vc) = &c.named_vars()[0];
    assert_eq!(ka, kc);
    assert_ne!(
        va.as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap(),
        vc.as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    );
}
