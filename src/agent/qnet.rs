//! The option learners' Q-network: an MLP with ReLUs on tch, and a plain copy of its weights
//! that chooses the actions.
//!
//! Why the copy: a one-row forward pass is ~6,000 multiply-adds, which libtorch spends about
//! 20 µs dispatching (several operators, each allocating its output); the copy computes the
//! same Q-values in about a microsecond. Learning stays on libtorch; the copy is refreshed
//! after every gradient step and every load.

use tch::nn::{self, Module};
use tch::Tensor;

/// An MLP `inputs -> hidden.. -> outputs` with ReLU between layers; its variables are named
/// `l0.weight`, `l0.bias`, .., `out.weight`, `out.bias` under the path it is built on.
#[derive(Debug)]
pub struct QNetwork {
    layers: Vec<nn::Linear>,
}

impl QNetwork {
    /// A network with libtorch's default (Kaiming-uniform) initialisation.
    pub fn new(p: &nn::Path, inputs: i64, hidden: &[i64], outputs: i64) -> Self {
        let mut layers = Vec::with_capacity(hidden.len() + 1);
        let mut width = inputs;
        for (i, &h) in hidden.iter().enumerate() {
            layers.push(nn::linear(p / format!("l{i}"), width, h, Default::default()));
            width = h;
        }
        layers.push(nn::linear(p / "out", width, outputs, Default::default()));
        QNetwork { layers }
    }

    /// Q-values of a batch `[n, inputs]`, as `[n, outputs]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = self.layers[0].forward(x);
        for layer in &self.layers[1..] {
            h = layer.forward(&h.relu());
        }
        h
    }
}

/// The index of the largest value, the first of equals (as libtorch's `argmax`).
pub(crate) fn first_argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (k, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = k;
        }
    }
    best
}

/// One layer's weights, row-major `[outputs, inputs]`, and biases.
#[derive(Debug, Clone, Default)]
struct PlainLayer {
    weights: Vec<f32>,
    biases: Vec<f32>,
    inputs: usize,
}

/// The weights of a [`QNetwork`] as plain vectors, for acting.
#[derive(Debug, Clone, Default)]
pub struct PlainCopy {
    layers: Vec<PlainLayer>,
}

impl PlainCopy {
    /// A copy of `net`'s current weights.
    pub fn of(net: &QNetwork) -> Self {
        let mut copy = PlainCopy::default();
        copy.refresh(net);
        copy
    }

    /// Copies `net`'s current weights over these.
    pub fn refresh(&mut self, net: &QNetwork) {
        self.layers.resize_with(net.layers.len(), PlainLayer::default);
        for (plain, layer) in self.layers.iter_mut().zip(&net.layers) {
            let size = layer.ws.size();
            let (outputs, inputs) = (size[0] as usize, size[1] as usize);
            plain.weights.resize(outputs * inputs, 0.0);
            plain.biases.resize(outputs, 0.0);
            plain.inputs = inputs;
            layer.ws.copy_data(&mut plain.weights, outputs * inputs);
            match &layer.bs {
                Some(b) => b.copy_data(&mut plain.biases, outputs),
                None => plain.biases.fill(0.0),
            }
        }
    }

    /// The Q-values of one input.
    pub fn q_values(&self, input: &[f32]) -> Vec<f32> {
        let mut x = input.to_vec();
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let mut out: Vec<f32> = layer
                .weights
                .chunks_exact(layer.inputs)
                .zip(&layer.biases)
                .map(|(row, b)| b + row.iter().zip(&x).map(|(w, v)| w * v).sum::<f32>())
                .collect();
            if i < last {
                out.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            x = out;
        }
        x
    }

    /// The action of the largest Q-value (the first of equals, as `argmax` takes).
    pub fn greedy(&self, input: &[f32]) -> usize {
        first_argmax(&self.q_values(input))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn the_copy_computes_the_networks_q_values() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = QNetwork::new(&vs.root(), 12, &[64, 64], 18);
        let copy = PlainCopy::of(&net);
        let inputs = Tensor::rand([200, 12], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
        let expected = tch::no_grad(|| net.forward(&inputs));
        let mut same_action = 0;
        for row in 0..200 {
            let x: Vec<f32> = Vec::try_from(inputs.get(row)).unwrap();
            let want: Vec<f32> = Vec::try_from(expected.get(row)).unwrap();
            let got = copy.q_values(&x);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "row {row}: {g} vs {w}");
            }
            same_action += usize::from(copy.greedy(&x) == expected.get(row).argmax(0, false).int64_value(&[]) as usize);
        }
        assert_eq!(same_action, 200);
    }

    #[test]
    fn refresh_follows_the_weights() {
        tch::manual_seed(4);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = QNetwork::new(&vs.root(), 3, &[8], 4);
        let mut copy = PlainCopy::of(&net);
        let x = [0.5f32, -0.25, 1.0];
        let before = copy.q_values(&x);
        tch::no_grad(|| {
            for (_, mut v) in vs.variables() {
                let _ = v.g_add_scalar_(0.1);
            }
        });
        assert_eq!(copy.q_values(&x), before, "a copy, not a view");
        copy.refresh(&net);
        let want: Vec<f32> =
            Vec::try_from(tch::no_grad(|| net.forward(&Tensor::from_slice(&x).view([1, 3]))).get(0)).unwrap();
        for (g, w) in copy.q_values(&x).iter().zip(&want) {
            assert!((g - w).abs() < 1e-5);
        }
    }
}
