//! Adam with gradient-norm clipping, written out so that its state (the moment estimates and
//! the step count) can be saved in a checkpoint and restored exactly: tch's optimizers keep
//! theirs inside libtorch, out of reach. Same update as `torch.optim.Adam` (betas 0.9, 0.999,
//! eps 1e-8) after `clip_grad_norm_` (coefficient max_norm / (norm + 1e-6), at most 1).

use tch::{Kind, Tensor};

/// Adam's state for one network: the first and second moments of all its parameters, each
/// one flat tensor. The parameters themselves are made views into one flat tensor too, so that
/// a step is a dozen tensor operations on the whole network instead of a few per parameter:
/// libtorch spends microseconds dispatching each one, more than the arithmetic of a small MLP.
pub struct Adam {
    learning_rate: f64,
    max_grad_norm: f64,
    /// Parameters by name, sorted (the order of the flat tensors and of a checkpoint).
    names: Vec<String>,
    params: Vec<Tensor>,
    /// All parameters, end to end; `params` are views into it.
    flat: Tensor,
    m: Tensor,
    v: Tensor,
    /// Updates taken.
    t: i64,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl Adam {
    /// Adam over the variables of `vs`, which from now on share one flat storage (their values
    /// unchanged; write them through copies: tch 0.24's write_safetensors writes views wrong).
    pub fn new(vs: &tch::nn::VarStore, learning_rate: f64, max_grad_norm: f64) -> Self {
        let mut named: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let (names, mut params): (Vec<String>, Vec<Tensor>) = named.into_iter().unzip();
        let flat = tch::no_grad(|| Tensor::cat(&params.iter().map(|p| p.view([-1])).collect::<Vec<_>>(), 0));
        let mut offset = 0;
        for p in &mut params {
            let n = p.numel() as i64;
            let shape = p.size();
            p.set_data(&flat.narrow(0, offset, n).view(shape.as_slice()));
            offset += n;
        }
        let zeros = || Tensor::zeros([offset], (Kind::Float, tch::Device::Cpu));
        Adam { learning_rate, max_grad_norm, m: zeros(), v: zeros(), names, params, flat, t: 0 }
    }

    /// One step on `loss`: gradients, clipping, update.
    pub fn step(&mut self, loss: &Tensor) {
        // Gradients as new tensors (nothing accumulates in the parameters' .grad to zero).
        let grads = Tensor::run_backward(&[loss], &self.params, false, false);
        tch::no_grad(|| {
            let g = Tensor::cat(&grads.iter().map(|g| g.view([-1])).collect::<Vec<_>>(), 0);
            let norm = g.norm().double_value(&[]);
            let g = g * (self.max_grad_norm / (norm + 1e-6)).min(1.0);
            self.t += 1;
            let correction1 = 1.0 - BETA1.powi(self.t as i32);
            let correction2 = 1.0 - BETA2.powi(self.t as i32);
            // m <- beta1 m + (1 - beta1) g;  v <- beta2 v + (1 - beta2) g^2
            let _ = self.m.lerp_(&g, 1.0 - BETA1);
            let _ = self.v.lerp_(&g.square(), 1.0 - BETA2);
            // p <- p - lr / c1 * m / (sqrt(v) / sqrt(c2) + eps), as torch.optim.Adam.
            let mut denom = self.v.sqrt();
            let _ = denom.g_div_scalar_(correction2.sqrt());
            let _ = denom.g_add_scalar_(EPS);
            let _ = self.flat.addcdiv_(&(&self.m * (-self.learning_rate / correction1)), &denom);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Three steps on loss = sum(c_i x_i^2), the first with its gradient clipped, against Adam
    /// written out in f64 scalars.
    #[test]
    fn steps_match_adam_written_out() {
        let (lr, max_norm) = (0.1, 12.5);
        let c = [1.0, 3.0, 0.5];
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let x = vs.root().var_copy("x", &Tensor::from_slice(&[1.0f32, -2.0, 4.0]));
        let coefficients = Tensor::from_slice(&[c[0] as f32, c[1] as f32, c[2] as f32]);
        let mut adam = Adam::new(&vs, lr, max_norm);
        let (mut want, mut m, mut v) = ([1.0f64, -2.0, 4.0], [0.0f64; 3], [0.0f64; 3]);
        for t in 1..=3 {
            adam.step(&(&coefficients * x.square()).sum(Kind::Float));
            let g: Vec<f64> = (0..3).map(|i| 2.0 * c[i] * want[i]).collect();
            let norm = g.iter().map(|g| g * g).sum::<f64>().sqrt();
            let scale = (max_norm / (norm + 1e-6)).min(1.0);
            assert_eq!(t == 1, scale < 1.0, "clipping only on the first step");
            for i in 0..3 {
                let g = g[i] * scale;
                m[i] = BETA1 * m[i] + (1.0 - BETA1) * g;
                v[i] = BETA2 * v[i] + (1.0 - BETA2) * g * g;
                let (c1, c2) = (1.0 - BETA1.powi(t), 1.0 - BETA2.powi(t));
                want[i] -= lr / c1 * m[i] / ((v[i]).sqrt() / c2.sqrt() + EPS);
            }
            let got = Vec::<f32>::try_from(&x).unwrap();
            for i in 0..3 {
                assert!((got[i] as f64 - want[i]).abs() < 1e-5, "step {t}: {got:?} vs {want:?}");
            }
        }
    }
}
