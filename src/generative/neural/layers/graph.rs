//! Graph convolution (Kipf & Welling 2017): `H' = Â H W + b` with the symmetrically
//! normalised adjacency `Â = D̃^{-1/2} (A + I) D̃^{-1/2}`, `D̃_ii = Σ_j (A + I)_ij`.

use candle_core::{Module, Tensor};
use candle_nn::{Linear, VarBuilder};

/// `D̃^{-1/2} (A + I) D̃^{-1/2}` for a (possibly weighted, non-negative) adjacency `a` `(N, N)`
/// or a batch `(B, N, N)`. Self-loops are added when `self_loops`; rows with zero degree stay zero.
///
/// # Errors
/// A non-square adjacency.
pub fn normalized_adjacency(a: &Tensor, self_loops: bool) -> candle_core::Result<Tensor> {
    let dims = a.dims();
    let r = dims.len();
    if r < 2 || dims[r - 1] != dims[r - 2] {
        candle_core::bail!("normalized_adjacency: adjacency must be (.., N, N), got {dims:?}");
    }
    let n = dims[r - 1];
    let a = if self_loops {
        a.broadcast_add(&Tensor::eye(n, a.dtype(), a.device())?)?
    } else {
        a.clone()
    };
    let deg = a.sum_keepdim(r - 1)?; // (.., N, 1)
    let pos = deg.gt(0.0)?;
    let ones = deg.ones_like()?;
    // Zero-degree rows: use 1 inside the root (no inf/NaN), then zero them.
    let inv_sqrt = pos.where_cond(&deg, &ones)?.sqrt()?.recip()?;
    let inv_sqrt = pos.where_cond(&inv_sqrt, &deg.zeros_like()?)?;
    let dt = inv_sqrt.transpose(r - 2, r - 1)?; // (.., 1, N)
    a.broadcast_mul(&inv_sqrt)?.broadcast_mul(&dt)
}

/// One graph-convolution layer `X ↦ Â X W + b` for node features `X` `(N, F)` or `(B, N, F)`.
#[derive(Clone, Debug)]
pub struct GraphConv {
    lin: Linear,
    bias: Tensor,
}

impl GraphConv {
    /// Creates `vb.pp("lin")` (weight only) mapping `input → output` features and `bias`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(input: usize, output: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        if input == 0 || output == 0 {
            candle_core::bail!("GraphConv: zero size {input} -> {output}");
        }
        let bound = 1.0 / (input as f64).sqrt();
        let bias = vb.get_with_hints(
            output,
            "bias",
            candle_nn::Init::Uniform {
                lo: -bound,
                up: bound,
            },
        )?;
        Ok(Self {
            lin: candle_nn::linear_no_bias(input, output, vb.pp("lin"))?,
            bias,
        })
    }

    /// `Â X W + b` with `adj_norm` from [`normalized_adjacency`].
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn forward(&self, x: &Tensor, adj_norm: &Tensor) -> candle_core::Result<Tensor> {
        let xw = self.lin.forward(x)?;
        adj_norm.broadcast_matmul(&xw)?.broadcast_add(&self.bias)
    }
}
