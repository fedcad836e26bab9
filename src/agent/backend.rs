//! Where a learner's training passes run: plain Rust (the default; [`super::mlp`]) or libtorch
//! (`backend = "torch"`, cargo feature `torch`; `torch_mlp`), on the CPU or CUDA. A
//! learner asks [`Passes`] for a forward pass it can differentiate and for the gradient; it
//! never sees which backend computed them.

use serde::{Deserialize, Serialize};

use super::mlp::{Mlp, Trace};

/// The engine of the training passes (`backend` in a learner's config section).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// Plain Rust: no libtorch; fastest for these small networks on a CPU.
    #[default]
    Rust,
    /// libtorch through tch (cargo feature `torch`, `make build-torch`).
    Torch,
}

/// The device of the libtorch backend (`device`; the plain backend runs on the CPU).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    /// The CPU.
    #[default]
    Cpu,
    /// The first CUDA device (libtorch built with CUDA).
    Cuda,
}

/// Checks that this build can run `backend` on `device`: `Err((key, what is wrong))`.
pub fn check(backend: Backend, device: Device) -> Result<(), (&'static str, String)> {
    match (backend, device) {
        (Backend::Rust, Device::Cuda) => Err(("device", "\"cuda\" needs backend = \"torch\"".to_owned())),
        (Backend::Torch, _) if !cfg!(feature = "torch") => Err((
            "backend",
            "\"torch\" needs hsg built with feature `torch` (make build-torch); \"rust\" needs nothing".to_owned(),
        )),
        #[cfg(feature = "torch")]
        (Backend::Torch, Device::Cuda) if !tch::Cuda::is_available() => {
            Err(("device", "\"cuda\": libtorch sees no CUDA device here".to_owned()))
        }
        _ => Ok(()),
    }
}

/// The training passes of one network on its backend.
pub enum Passes {
    /// Plain Rust: the last pass's trace.
    Rust(Trace),
    /// libtorch: a copy of the network's shape and the last pass's graph.
    #[cfg(feature = "torch")]
    Torch(Box<super::torch_mlp::TorchMlp>),
}

impl Passes {
    /// Passes for networks shaped as `net` on `backend` (checked by [`check`] first).
    pub fn new(backend: Backend, device: Device, net: &Mlp) -> Self {
        match backend {
            Backend::Rust => {
                let _ = (device, net);
                Passes::Rust(Trace::default())
            }
            #[cfg(feature = "torch")]
            Backend::Torch => {
                let device = match device {
                    Device::Cpu => tch::Device::Cpu,
                    Device::Cuda => tch::Device::Cuda(0),
                };
                Passes::Torch(Box::new(super::torch_mlp::TorchMlp::new(net, device)))
            }
            #[cfg(not(feature = "torch"))]
            Backend::Torch => unreachable!("backend::check refuses the torch backend in this build"),
        }
    }

    /// `net`'s outputs of `rows` inputs, remembered for [`Self::backward`].
    pub fn forward(&mut self, net: &Mlp, input: &[f32], rows: usize) -> Vec<f32> {
        match self {
            Passes::Rust(trace) => {
                net.forward_traced(input, rows, trace);
                trace.output().to_vec()
            }
            #[cfg(feature = "torch")]
            Passes::Torch(torch) => torch.forward(net, input, rows),
        }
    }

    /// The parameters' gradient of sum(outputs * `output_gradient`) for the last forward pass.
    pub fn backward(&mut self, net: &Mlp, output_gradient: &[f32], gradient: &mut [f32]) {
        match self {
            Passes::Rust(trace) => net.backward(trace, output_gradient, gradient),
            #[cfg(feature = "torch")]
            Passes::Torch(torch) => torch.backward(output_gradient, gradient),
        }
    }
}
