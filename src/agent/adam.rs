//! Adam with gradient-norm clipping, written out so that its state (the moment estimates and
//! the step count) can be saved in a checkpoint and restored exactly: tch's optimizers keep
//! theirs inside libtorch, out of reach. Same update as `torch.optim.Adam` (betas 0.9, 0.999,
//! eps 1e-8) after `clip_grad_norm_` (coefficient max_norm / (norm + 1e-6), at most 1).

use tch::{Kind, Tensor};

/// Adam's state for one network: a first and second moment per parameter.
pub struct Adam {
    learning_rate: f64,
    max_grad_norm: f64,
    /// Parameters by name, sorted (the order of `m`, `v` and of a checkpoint).
    names: Vec<String>,
    params: Vec<Tensor>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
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
        let zeros = |p: &Tensor| p.zeros_like();
        Adam {
            learning_rate,
            max_grad_norm,
            m: params.iter().map(zeros).collect(),
            v: params.iter().map(zeros).collect(),
            names,
            params,
            t: 0,
        }
    }

    /// One step on `loss`: gradients, clipping, update.
    pub fn step(&mut self, loss: &Tensor) {
        for p in &mut self.params {
            p.zero_grad();
        }
        loss.backward();
        tch::no_grad(|| {
            let grads: Vec<Tensor> = self.params.iter().map(Tensor::grad).collect();
            let norm = grads.iter().map(|g| g.square().sum(Kind::Double).double_value(&[])).sum::<f64>().sqrt();
            let clip = (self.max_grad_norm / (norm + 1e-6)).min(1.0);
            self.t += 1;
            let correction1 = 1.0 - BETA1.powi(self.t as i32);
            let correction2 = 1.0 - BETA2.powi(self.t as i32);
            for (i, g) in grads.iter().enumerate() {
                let g = g * clip;
                let _ = self.m[i].g_mul_scalar_(BETA1).g_add_(&(&g * (1.0 - BETA1)));
                let _ = self.v[i].g_mul_scalar_(BETA2).g_add_(&(g.square() * (1.0 - BETA2)));
                let denom = self.v[i].sqrt() / correction2.sqrt() + EPS;
                let _ = self.params[i].g_sub_(&(&self.m[i] / denom * (self.learning_rate / correction1)));
            }
        });
    }

    /// The state as named tensors (`adam.m.NAME`, `adam.v.NAME`, `adam.t`).
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for (i, name) in self.names.iter().enumerate() {
            out.push((format!("adam.m.{name}"), self.m[i].shallow_clone()));
            out.push((format!("adam.v.{name}"), self.v[i].shallow_clone()));
        }
        out.push(("adam.t".to_owned(), Tensor::from_slice(&[self.t])));
        out
    }

    /// Restores the state from `tensors` (as [`Self::state`] names them).
    pub fn restore(&mut self, tensors: &std::collections::HashMap<String, Tensor>) -> Result<(), String> {
        let get = |key: &str| tensors.get(key).ok_or_else(|| format!("no tensor \"{key}\""));
        tch::no_grad(|| -> Result<(), String> {
            for (i, name) in self.names.iter().enumerate() {
                self.m[i].copy_(get(&format!("adam.m.{name}"))?);
                self.v[i].copy_(get(&format!("adam.v.{name}"))?);
            }
            Ok(())
        })?;
        self.t = get("adam.t")?.int64_value(&[0]);
        Ok(())
    }
}
