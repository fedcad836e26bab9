//! Adam with gradient-norm clipping, written out so that its state (the moment estimates and
//! the step count) can be saved in a checkpoint and restored exactly: tch's optimizers keep
//! theirs inside libtorch, out of reach. Same update as `torch.optim.Adam` (betas 0.9, 0.999,
//! eps 1e-8) after `clip_grad_norm_` (coefficient max_norm / (norm + 1e-6), at most 1).

use tch::{Kind, Tensor};

/// Adam's state for one network: the first and second moments of all its parameters, each
/// one flat tensor (a few large tensor operations per step instead of many small ones).
pub struct Adam {
    learning_rate: f64,
    max_grad_norm: f64,
    /// Parameters by name, sorted (the order of the flat moments and of a checkpoint).
    names: Vec<String>,
    params: Vec<Tensor>,
    m: Tensor,
    v: Tensor,
    /// Updates taken.
    t: i64,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl Adam {
    /// Adam over the variables of `vs`.
    pub fn new(vs: &tch::nn::VarStore, learning_rate: f64, max_grad_norm: f64) -> Self {
        let mut named: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let (names, params): (Vec<String>, Vec<Tensor>) = named.into_iter().unzip();
        let n: i64 = params.iter().map(Tensor::numel).sum::<usize>() as i64;
        let zeros = || Tensor::zeros([n], (Kind::Float, tch::Device::Cpu));
        Adam { learning_rate, max_grad_norm, m: zeros(), v: zeros(), names, params, t: 0 }
    }

    /// One step on `loss`: gradients, clipping, update.
    pub fn step(&mut self, loss: &Tensor) {
        for p in &mut self.params {
            p.zero_grad();
        }
        loss.backward();
        tch::no_grad(|| {
            let flat: Vec<Tensor> = self.params.iter().map(|p| p.grad().view([-1])).collect();
            let g = Tensor::cat(&flat, 0);
            let norm = g.norm().double_value(&[]);
            let g = g * (self.max_grad_norm / (norm + 1e-6)).min(1.0);
            self.t += 1;
            let correction1 = 1.0 - BETA1.powi(self.t as i32);
            let correction2 = 1.0 - BETA2.powi(self.t as i32);
            let _ = self.m.g_mul_scalar_(BETA1).g_add_(&(&g * (1.0 - BETA1)));
            let _ = self.v.g_mul_scalar_(BETA2).g_add_(&(g.square() * (1.0 - BETA2)));
            let update = &self.m / (self.v.sqrt() / correction2.sqrt() + EPS) * (self.learning_rate / correction1);
            let mut offset = 0;
            for p in &mut self.params {
                let n = p.numel() as i64;
                let _ = p.g_sub_(&update.narrow(0, offset, n).view_as(p));
                offset += n;
            }
        });
    }

    /// The moments of parameter `i` (views into the flat tensors).
    fn moments(&self, i: usize) -> (Tensor, Tensor) {
        let offset: i64 = self.params[..i].iter().map(|p| p.numel() as i64).sum();
        let n = self.params[i].numel() as i64;
        let shape = self.params[i].size();
        (self.m.narrow(0, offset, n).view(shape.as_slice()), self.v.narrow(0, offset, n).view(shape.as_slice()))
    }

    /// The state as named tensors (`adam.m.NAME`, `adam.v.NAME`, `adam.t`).
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for (i, name) in self.names.iter().enumerate() {
            let (m, v) = self.moments(i);
            // Copies, not the views: tch 0.24's write_safetensors wrote these narrow views'
            // data wrong (the resume test caught it).
            out.push((format!("adam.m.{name}"), m.copy()));
            out.push((format!("adam.v.{name}"), v.copy()));
        }
        out.push(("adam.t".to_owned(), Tensor::from_slice(&[self.t])));
        out
    }

    /// Restores the state from `tensors` (as [`Self::state`] names them).
    pub fn restore(&mut self, tensors: &std::collections::HashMap<String, Tensor>) -> Result<(), String> {
        let get = |key: &str| tensors.get(key).ok_or_else(|| format!("no tensor \"{key}\""));
        tch::no_grad(|| -> Result<(), String> {
            for (i, name) in self.names.iter().enumerate() {
                let (mut m, mut v) = self.moments(i);
                m.copy_(get(&format!("adam.m.{name}"))?);
                v.copy_(get(&format!("adam.v.{name}"))?);
            }
            Ok(())
        })?;
        self.t = get("adam.t")?.int64_value(&[0]);
        Ok(())
    }
}
