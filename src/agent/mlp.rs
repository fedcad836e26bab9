//! The option learners' networks in plain Rust: a multilayer perceptron, its forward pass (batched,
//! or one row for acting), and the gradient of its parameters by backpropagation.
//!
//! Why not libtorch: these networks are small (a 12-64-64-18 Q-network, 64-wide PPO networks),
//! where libtorch spends more time dispatching each operator than multiplying, and linking it
//! costs every `hsg` process 0.7 s of start-up. The matrix products go through `matrixmultiply`
//! (pure Rust, AVX/FMA kernels chosen at run time, single-threaded: the same input gives the same
//! bits on a machine). `backend = "torch"` (`torch_mlp`) computes the same gradients on
//! libtorch, for CUDA.
//!
//! Parameters live in one flat vector, layer by layer: `l0.weight` (`[out, in]`, row-major, as
//! PyTorch's `nn.Linear` stores it), `l0.bias`, `l1.weight`, .., `out.weight`, `out.bias`, so the
//! weights files load into a PyTorch `nn.Sequential` of `Linear` layers by name, and Adam works
//! on the whole network in one loop.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::tensors::{Array, TensorFile};

/// The nonlinearity between layers (none after the last).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// max(0, x): DQN's Q-networks.
    Relu,
    /// tanh: PPO's policy and value networks (baselines' MuJoCo MLPs).
    Tanh,
}

impl Activation {
    /// The name written into weights files (`relu`, `tanh`).
    pub fn name(self) -> &'static str {
        match self {
            Activation::Relu => "relu",
            Activation::Tanh => "tanh",
        }
    }
}

/// One named parameter tensor of an [`Mlp`]: where it lies in the flat vector and its shape.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParameterTensor {
    /// `l0.weight`, `l0.bias`, .., `out.weight`, `out.bias`.
    pub name: String,
    /// `[outputs, inputs]` for a weight, `[outputs]` for a bias.
    pub shape: Vec<usize>,
    /// Its range in [`Mlp::parameters`].
    pub range: std::ops::Range<usize>,
}

/// A multilayer perceptron `sizes[0] -> sizes[1] -> .. -> sizes[last]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    activation: Activation,
    parameters: Vec<f32>,
}

/// What a traced forward pass keeps for [`Mlp::backward`]: the input and every layer's output
/// (after its activation; the last without one).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    rows: usize,
    input: Vec<f32>,
    outputs: Vec<Vec<f32>>,
}

impl Trace {
    /// The network's output of the traced pass, `[rows, outputs]` row-major.
    pub fn output(&self) -> &[f32] {
        self.outputs.last().map_or(&[], Vec::as_slice)
    }
}

impl Mlp {
    /// A network with PyTorch's default `nn.Linear` initialisation: weights and biases uniform in
    /// ±1/sqrt(inputs) (Kaiming-uniform with a = sqrt(5)), drawn from `rng`.
    pub fn new(sizes: &[usize], activation: Activation, rng: &mut impl Rng) -> Self {
        assert!(sizes.len() >= 2 && sizes.iter().all(|&s| s > 0), "an MLP has an input and an output width, all > 0");
        let mut net = Mlp { sizes: sizes.to_vec(), activation, parameters: vec![0.0; Self::count(sizes)] };
        for (l, layer) in net.tensors().chunks(2).enumerate() {
            let bound = 1.0 / (sizes[l] as f32).sqrt();
            for tensor in layer {
                for p in &mut net.parameters[tensor.range.clone()] {
                    *p = rng.gen_range(-bound..bound);
                }
            }
        }
        net
    }

    /// A network with orthogonal weights (OpenAI baselines' `ortho_init`: the orthonormal
    /// factor of a Gaussian matrix, times a gain) and zero biases; `gains` has one entry per
    /// layer (baselines' PPO: sqrt(2) for hidden layers, 0.01 for the policy's output, 1 for
    /// the value's).
    pub fn orthogonal(sizes: &[usize], activation: Activation, gains: &[f32], rng: &mut impl Rng) -> Self {
        assert_eq!(gains.len(), sizes.len() - 1, "one gain per layer");
        let mut net = Mlp { sizes: sizes.to_vec(), activation, parameters: vec![0.0; Self::count(sizes)] };
        let normal = rand_distr::StandardNormal;
        for (l, layer) in net.tensors().chunks(2).enumerate() {
            let (inputs, outputs) = (sizes[l], sizes[l + 1]);
            // QR of the taller orientation: its Q has orthonormal columns.
            let (rows, cols) = (inputs.max(outputs), inputs.min(outputs));
            let gaussian = nalgebra::DMatrix::<f64>::from_fn(rows, cols, |_, _| rng.sample::<f64, _>(normal));
            let qr = gaussian.qr();
            let (mut q, r) = (qr.q(), qr.r());
            // Signs from R's diagonal, so the draw is uniform over orthogonal matrices.
            for j in 0..cols {
                if r[(j, j)] < 0.0 {
                    q.column_mut(j).neg_mut();
                }
            }
            let weights = &mut net.parameters[layer[0].range.clone()];
            for o in 0..outputs {
                for i in 0..inputs {
                    let w = if outputs >= inputs { q[(o, i)] } else { q[(i, o)] };
                    weights[o * inputs + i] = gains[l] * w as f32;
                }
            }
        }
        net
    }

    /// A network with these parameters (in [`Self::tensors`] order).
    pub fn from_parameters(sizes: &[usize], activation: Activation, parameters: Vec<f32>) -> Option<Self> {
        (sizes.len() >= 2 && parameters.len() == Self::count(sizes)).then(|| Mlp {
            sizes: sizes.to_vec(),
            activation,
            parameters,
        })
    }

    /// The number of parameters of a network of these widths.
    pub fn count(sizes: &[usize]) -> usize {
        sizes.windows(2).map(|w| w[1] * w[0] + w[1]).sum()
    }

    /// The layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The nonlinearity between layers.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Every parameter, in [`Self::tensors`] order.
    pub fn parameters(&self) -> &[f32] {
        &self.parameters
    }

    /// Every parameter, to update in place (an optimizer step, a target network's copy).
    pub fn parameters_mut(&mut self) -> &mut [f32] {
        &mut self.parameters
    }

    /// The named parameter tensors, in the order they lie in [`Self::parameters`].
    pub fn tensors(&self) -> Vec<ParameterTensor> {
        let last = self.sizes.len() - 2;
        let mut offset = 0;
        let mut out = Vec::with_capacity(2 * (last + 1));
        for (i, w) in self.sizes.windows(2).enumerate() {
            let name = if i == last { "out".to_owned() } else { format!("l{i}") };
            let (inputs, outputs) = (w[0], w[1]);
            out.push(ParameterTensor {
                name: format!("{name}.weight"),
                shape: vec![outputs, inputs],
                range: offset..offset + outputs * inputs,
            });
            offset += outputs * inputs;
            out.push(ParameterTensor {
                name: format!("{name}.bias"),
                shape: vec![outputs],
                range: offset..offset + outputs,
            });
            offset += outputs;
        }
        out
    }

    /// Adds the parameter tensors to `file` under their names (`l0.weight`, ..), each after
    /// `prefix` (`""`, or `"policy."` for a file holding several networks).
    pub fn write_to(&self, file: &mut TensorFile, prefix: &str) {
        for t in self.tensors() {
            file.insert(format!("{prefix}{}", t.name), Array::f32(self.parameters[t.range].to_vec()).shaped(t.shape));
        }
    }

    /// Takes the parameters from tensors written by [`Self::write_to`]; `Err` names a tensor
    /// that is missing or of another shape than this network's (nothing changes then).
    pub fn read_from(&mut self, file: &TensorFile, prefix: &str) -> Result<(), String> {
        let mut parameters = Vec::with_capacity(self.parameters.len());
        for t in self.tensors() {
            let name = format!("{prefix}{}", t.name);
            let values = file.f32(&name)?;
            let shape = &file.arrays[&name].shape;
            if *shape != t.shape {
                return Err(format!("{name} is {shape:?}; this network needs {:?}", t.shape));
            }
            parameters.extend_from_slice(values);
        }
        self.parameters = parameters;
        Ok(())
    }

    /// The outputs of `rows` inputs (`input` is `[rows, sizes[0]]`, row-major), `[rows, outputs]`.
    pub fn forward(&self, input: &[f32], rows: usize) -> Vec<f32> {
        let mut trace = Trace::default();
        self.forward_traced(input, rows, &mut trace);
        trace.outputs.pop().unwrap_or_default()
    }

    /// The forward pass of `rows` inputs, keeping in `trace` what [`Self::backward`] needs (the
    /// trace's buffers are reused from call to call).
    pub fn forward_traced(&self, input: &[f32], rows: usize, trace: &mut Trace) {
        assert_eq!(input.len(), rows * self.sizes[0], "input is [rows, {}]", self.sizes[0]);
        trace.rows = rows;
        trace.input.clear();
        trace.input.extend_from_slice(input);
        let layers = self.sizes.len() - 1;
        trace.outputs.resize_with(layers, Vec::new);
        for l in 0..layers {
            let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
            let (weights, biases) = self.layer(l);
            let (done, rest) = trace.outputs.split_at_mut(l);
            let x = if l == 0 { &trace.input } else { &done[l - 1] };
            let out = &mut rest[0];
            out.clear();
            if rows == 1 {
                // One input (an action to choose): a dot product per output. sgemm would pack
                // the whole weight matrix first, which cost more than the products (perf).
                out.extend(weights.chunks_exact(inputs).zip(biases).map(|(row, b)| b + dot(row, x)));
            } else {
                for _ in 0..rows {
                    out.extend_from_slice(biases);
                }
            }
            // out[rows, outputs] += x[rows, inputs] . weights^T
            // SAFETY: the strides describe the slices' row-major shapes, checked above and by
            // construction of the flat parameter vector.
            if rows > 1 {
                unsafe {
                    matrixmultiply::sgemm(
                        rows,
                        inputs,
                        outputs,
                        1.0,
                        x.as_ptr(),
                        inputs as isize,
                        1,
                        weights.as_ptr(),
                        1,
                        inputs as isize,
                        1.0,
                        out.as_mut_ptr(),
                        outputs as isize,
                        1,
                    );
                }
            }
            if l + 1 < layers {
                match self.activation {
                    Activation::Relu => out.iter_mut().for_each(|v| *v = v.max(0.0)),
                    Activation::Tanh => out.iter_mut().for_each(|v| *v = v.tanh()),
                }
            }
        }
    }

    /// The gradient of a loss with respect to every parameter, given the traced pass and the
    /// loss's gradient with respect to its outputs (`[rows, outputs]`); written into `gradient`
    /// (in [`Self::tensors`] order, overwritten).
    pub fn backward(&self, trace: &Trace, output_gradient: &[f32], gradient: &mut [f32]) {
        let rows = trace.rows;
        let layers = self.sizes.len() - 1;
        assert_eq!(output_gradient.len(), rows * self.sizes[layers], "output gradient is [rows, outputs]");
        assert_eq!(gradient.len(), self.parameters.len(), "one gradient per parameter");
        let mut g = output_gradient.to_vec();
        let mut below = Vec::new();
        for l in (0..layers).rev() {
            let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
            let x = if l == 0 { &trace.input } else { &trace.outputs[l - 1] };
            let offset = self.layer_offset(l);
            let (dw, db) = gradient[offset..offset + outputs * inputs + outputs].split_at_mut(outputs * inputs);
            db.fill(0.0);
            for row in g.chunks_exact(outputs) {
                db.iter_mut().zip(row).for_each(|(d, v)| *d += v);
            }
            // dw[outputs, inputs] = g^T[outputs, rows] . x[rows, inputs]
            // SAFETY: as in forward_traced.
            unsafe {
                matrixmultiply::sgemm(
                    outputs,
                    rows,
                    inputs,
                    1.0,
                    g.as_ptr(),
                    1,
                    outputs as isize,
                    x.as_ptr(),
                    inputs as isize,
                    1,
                    0.0,
                    dw.as_mut_ptr(),
                    inputs as isize,
                    1,
                );
            }
            if l == 0 {
                break;
            }
            // The gradient at the layer below's output: g . weights, through its activation.
            let (weights, _) = self.layer(l);
            below.clear();
            below.resize(rows * inputs, 0.0);
            // SAFETY: as in forward_traced.
            unsafe {
                matrixmultiply::sgemm(
                    rows,
                    outputs,
                    inputs,
                    1.0,
                    g.as_ptr(),
                    outputs as isize,
                    1,
                    weights.as_ptr(),
                    inputs as isize,
                    1,
                    0.0,
                    below.as_mut_ptr(),
                    inputs as isize,
                    1,
                );
            }
            match self.activation {
                Activation::Relu => below.iter_mut().zip(x).for_each(|(d, &h)| *d = if h > 0.0 { *d } else { 0.0 }),
                Activation::Tanh => below.iter_mut().zip(x).for_each(|(d, &h)| *d *= 1.0 - h * h),
            }
            std::mem::swap(&mut g, &mut below);
        }
    }

    fn layer_offset(&self, l: usize) -> usize {
        Self::count(&self.sizes[..=l])
    }

    /// Layer `l`'s weights (`[outputs, inputs]`) and biases.
    fn layer(&self, l: usize) -> (&[f32], &[f32]) {
        let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
        let offset = self.layer_offset(l);
        self.parameters[offset..offset + outputs * inputs + outputs].split_at(outputs * inputs)
    }
}

/// The dot product of two equal-length slices, in eight lanes (so that it vectorises; a plain
/// sum's fixed order would not).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0f32; 8];
    let (chunks_a, chunks_b) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = chunks_a.remainder().iter().zip(chunks_b.remainder()).map(|(x, y)| x * y).sum();
    for (ca, cb) in chunks_a.zip(chunks_b) {
        for l in 0..8 {
            lanes[l] += ca[l] * cb[l];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// The index of the largest value, the first of equals (as libtorch's `argmax`).
pub fn first_argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (k, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = k;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn net(activation: Activation) -> Mlp {
        Mlp::new(&[3, 5, 4, 2], activation, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))
    }

    #[test]
    fn orthogonal_weights_have_orthonormal_rows_or_columns_times_the_gain() {
        let n = Mlp::orthogonal(
            &[3, 5, 2],
            Activation::Tanh,
            &[2f32.sqrt(), 0.01],
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(4),
        );
        let t = n.tensors();
        let w0 = &n.parameters()[t[0].range.clone()]; // [5, 3]: orthonormal columns
        for a in 0..3 {
            for b in 0..3 {
                let dot: f32 = (0..5).map(|o| w0[o * 3 + a] * w0[o * 3 + b]).sum::<f32>() / 2.0;
                assert!((dot - if a == b { 1.0 } else { 0.0 }).abs() < 1e-5, "columns {a},{b}: {dot}");
            }
        }
        let w1 = &n.parameters()[t[2].range.clone()]; // [2, 5]: orthonormal rows
        for a in 0..2 {
            for b in 0..2 {
                let dot: f32 = (0..5).map(|i| w1[a * 5 + i] * w1[b * 5 + i]).sum::<f32>() / 1e-4;
                assert!((dot - if a == b { 1.0 } else { 0.0 }).abs() < 1e-3, "rows {a},{b}: {dot}");
            }
        }
        assert!(n.parameters()[t[1].range.clone()].iter().all(|&b| b == 0.0), "zero biases");
    }

    #[test]
    fn tensors_tile_the_parameters_in_pytorchs_names() {
        let n = net(Activation::Relu);
        let names: Vec<_> = n.tensors().iter().map(|t| t.name.clone()).collect();
        assert_eq!(names, ["l0.weight", "l0.bias", "l1.weight", "l1.bias", "out.weight", "out.bias"]);
        assert_eq!(n.tensors().last().unwrap().range.end, n.parameters().len());
        assert_eq!(n.parameters().len(), 3 * 5 + 5 + 5 * 4 + 4 + 4 * 2 + 2);
        // Bounds: 1/sqrt(fan-in) of each layer.
        let t = n.tensors();
        assert!(n.parameters()[t[0].range.clone()].iter().all(|w| w.abs() < 1.0 / 3f32.sqrt()));
        assert!(n.parameters()[t[4].range.clone()].iter().all(|w| w.abs() < 0.5));
        assert!(n.parameters()[t[4].range.clone()].iter().any(|w| w.abs() > 0.25), "drawn over the whole range");
    }

    /// The forward pass against the layers written out as sums.
    #[test]
    fn forward_is_the_layers_written_out() {
        for activation in [Activation::Relu, Activation::Tanh] {
            let n = net(activation);
            let x = [0.5f32, -1.0, 2.0, 0.1, 0.2, -0.3];
            let got = n.forward(&x, 2);
            for r in 0..2 {
                let mut h: Vec<f32> = x[r * 3..(r + 1) * 3].to_vec();
                for (l, w) in n.sizes().windows(2).enumerate() {
                    let (wt, bt) = (&n.tensors()[2 * l], &n.tensors()[2 * l + 1]);
                    let (weights, biases) = (&n.parameters()[wt.range.clone()], &n.parameters()[bt.range.clone()]);
                    let mut out: Vec<f32> = (0..w[1])
                        .map(|j| biases[j] + (0..w[0]).map(|k| weights[j * w[0] + k] * h[k]).sum::<f32>())
                        .collect();
                    if l + 2 < n.sizes().len() {
                        out.iter_mut().for_each(|v| {
                            *v = match activation {
                                Activation::Relu => v.max(0.0),
                                Activation::Tanh => v.tanh(),
                            }
                        });
                    }
                    h = out;
                }
                for (g, w) in got[r * 2..(r + 1) * 2].iter().zip(&h) {
                    assert!((g - w).abs() < 1e-6, "{activation:?} row {r}: {g} vs {w}");
                }
            }
        }
    }

    /// One row (the acting path, dot products) gives the batch path's outputs (sgemm).
    #[test]
    fn one_row_and_a_batch_agree() {
        let n = Mlp::new(&[12, 64, 64, 18], Activation::Relu, &mut rand_chacha::ChaCha8Rng::seed_from_u64(8));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let x: Vec<f32> = (0..5 * 12).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let batch = n.forward(&x, 5);
        for r in 0..5 {
            let one = n.forward(&x[r * 12..(r + 1) * 12], 1);
            for (a, b) in one.iter().zip(&batch[r * 18..(r + 1) * 18]) {
                assert!((a - b).abs() < 1e-5, "row {r}: {a} vs {b}");
            }
        }
    }

    /// Backpropagation against central finite differences (in f64 on the same network) of the
    /// loss sum(outputs * c) for a fixed c.
    #[test]
    fn backward_is_the_finite_difference_gradient() {
        for activation in [Activation::Relu, Activation::Tanh] {
            let n = net(activation);
            let rows = 4;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
            let x: Vec<f32> = (0..rows * 3).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let c: Vec<f32> = (0..rows * 2).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let mut trace = Trace::default();
            n.forward_traced(&x, rows, &mut trace);
            let mut gradient = vec![0.0; n.parameters().len()];
            n.backward(&trace, &c, &mut gradient);
            let loss = |p: &[f32]| -> f64 {
                let m = Mlp::from_parameters(n.sizes(), activation, p.to_vec()).unwrap();
                m.forward(&x, rows).iter().zip(&c).map(|(o, c)| f64::from(*o) * f64::from(*c)).sum()
            };
            for i in 0..n.parameters().len() {
                let h = 1e-3f32;
                let (mut up, mut down) = (n.parameters().to_vec(), n.parameters().to_vec());
                up[i] += h;
                down[i] -= h;
                let numeric = (loss(&up) - loss(&down)) / (2.0 * f64::from(h));
                let g = f64::from(gradient[i]);
                assert!((g - numeric).abs() < 2e-3, "{activation:?} parameter {i}: {g} vs {numeric}");
            }
            assert!(gradient.iter().any(|g| g.abs() > 0.05), "a gradient to compare");
        }
    }
}
