//! The same MLP's forward and backward passes on libtorch (cargo feature `torch`,
//! `backend = "torch"`): for CUDA, and as a cross-check of the plain-Rust passes. The parameters
//! stay in the [`Mlp`]; each pass copies them in, so acting, target networks, Adam and the files
//! are the same code for both backends.

use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use super::mlp::{Activation, Mlp};

/// An MLP of an [`Mlp`]'s shape on a libtorch device, and the output of its last pass.
pub struct TorchMlp {
    vs: nn::VarStore,
    layers: Vec<nn::Linear>,
    activation: Activation,
    /// Parameters in [`Mlp::tensors`] order (weight, bias per layer).
    parameters: Vec<Tensor>,
    output: Option<Tensor>,
}

impl TorchMlp {
    /// A libtorch copy of `net`'s shape on `device`.
    pub fn new(net: &Mlp, device: Device) -> Self {
        let vs = nn::VarStore::new(device);
        let sizes = net.sizes();
        let layers: Vec<nn::Linear> = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| nn::linear(vs.root() / format!("l{i}"), w[0] as i64, w[1] as i64, Default::default()))
            .collect();
        let parameters =
            layers.iter().flat_map(|l| [l.ws.shallow_clone(), l.bs.as_ref().expect("bias").shallow_clone()]).collect();
        TorchMlp { vs, layers, activation: net.activation(), parameters, output: None }
    }

    /// The outputs of `rows` inputs under `net`'s current parameters; keeps the graph for
    /// [`Self::backward`].
    pub fn forward(&mut self, net: &Mlp, input: &[f32], rows: usize) -> Vec<f32> {
        let device = self.vs.device();
        tch::no_grad(|| {
            for (p, t) in self.parameters.iter_mut().zip(net.tensors()) {
                let shape: Vec<i64> = t.shape.iter().map(|&s| s as i64).collect();
                p.copy_(&Tensor::from_slice(&net.parameters()[t.range]).view(shape.as_slice()).to_device(device));
            }
        });
        let x = Tensor::from_slice(input).view([rows as i64, net.sizes()[0] as i64]).to_device(device);
        let mut h = self.layers[0].forward(&x);
        for layer in &self.layers[1..] {
            h = layer.forward(&match self.activation {
                Activation::Relu => h.relu(),
                Activation::Tanh => h.tanh(),
            });
        }
        let out = Vec::<f32>::try_from(h.to_device(Device::Cpu).view([-1])).expect("f32 output");
        self.output = Some(h);
        out
    }

    /// The parameters' gradient of sum(output * `output_gradient`) for the last pass, in
    /// [`Mlp::tensors`] order.
    pub fn backward(&mut self, output_gradient: &[f32], gradient: &mut [f32]) {
        let output = self.output.take().expect("backward after forward");
        let g = Tensor::from_slice(output_gradient).view(output.size().as_slice()).to_device(output.device());
        let loss = (output * g).sum(Kind::Float);
        let grads = Tensor::run_backward(&[loss], &self.parameters, false, false);
        let mut offset = 0;
        for grad in grads {
            let flat = Vec::<f32>::try_from(grad.to_device(Device::Cpu).view([-1])).expect("f32 gradient");
            gradient[offset..offset + flat.len()].copy_from_slice(&flat);
            offset += flat.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The plain-Rust passes and libtorch's on the same weights and inputs: same outputs and
    /// same gradients to 1e-5, for both activations and the Q-network's shape.
    #[test]
    fn libtorch_computes_the_plain_passes_outputs_and_gradients() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (sizes, activation) in [(vec![12, 64, 64, 18], Activation::Relu), (vec![27, 64, 64, 8], Activation::Tanh)] {
            let net = Mlp::new(&sizes, activation, &mut rng);
            let rows = 32;
            let x: Vec<f32> = (0..rows * sizes[0]).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let c: Vec<f32> = (0..rows * sizes[3]).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let mut trace = super::super::mlp::Trace::default();
            net.forward_traced(&x, rows, &mut trace);
            let mut plain = vec![0.0; net.parameters().len()];
            net.backward(&trace, &c, &mut plain);
            let mut torch = TorchMlp::new(&net, Device::Cpu);
            let out = torch.forward(&net, &x, rows);
            let mut gradient = vec![0.0; net.parameters().len()];
            torch.backward(&c, &mut gradient);
            for (a, b) in trace.output().iter().zip(&out) {
                assert!((a - b).abs() < 1e-5, "{activation:?} output {a} vs libtorch {b}");
            }
            for (k, (a, b)) in plain.iter().zip(&gradient).enumerate() {
                assert!((a - b).abs() < 1e-5, "{activation:?} gradient {k}: {a} vs libtorch {b}");
            }
            assert!(gradient.iter().any(|g| g.abs() > 0.1));
        }
    }
}
