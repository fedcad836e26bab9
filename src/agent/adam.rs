//! Adam with gradient-norm clipping on a network's flat parameter vector, in plain Rust, with its
//! state (the moment estimates and the step count) open for checkpoints. The same update as
//! `torch.optim.Adam` (betas 0.9, 0.999) after `clip_grad_norm_` (coefficient
//! max_norm / (norm + 1e-6), at most 1).

/// Adam's state for one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Step size (PPO anneals it: [`Self::step_with`]).
    pub learning_rate: f64,
    /// The largest L2 norm of a gradient; larger ones are scaled down to it.
    pub max_grad_norm: f64,
    /// Added to the denominator (1e-8 in PyTorch; 1e-5 in baselines' PPO).
    pub eps: f64,
    /// First moments.
    m: Vec<f32>,
    /// Second moments.
    v: Vec<f32>,
    /// Updates taken.
    t: u64,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;

impl Adam {
    /// Adam over `n` parameters, PyTorch's eps (1e-8).
    pub fn new(n: usize, learning_rate: f64, max_grad_norm: f64) -> Self {
        Adam { learning_rate, max_grad_norm, eps: 1e-8, m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// One update of `parameters` along `gradient` (clipped in place first).
    pub fn step(&mut self, parameters: &mut [f32], gradient: &mut [f32]) {
        self.step_with(self.learning_rate, parameters, gradient);
    }

    /// One update with step size `learning_rate` instead of the configured one.
    pub fn step_with(&mut self, learning_rate: f64, parameters: &mut [f32], gradient: &mut [f32]) {
        assert_eq!(parameters.len(), self.m.len(), "Adam was made for {} parameters", self.m.len());
        assert_eq!(gradient.len(), self.m.len(), "one gradient per parameter");
        let norm = gradient.iter().map(|g| f64::from(*g) * f64::from(*g)).sum::<f64>().sqrt();
        let scale = (self.max_grad_norm / (norm + 1e-6)).min(1.0) as f32;
        if scale < 1.0 {
            gradient.iter_mut().for_each(|g| *g *= scale);
        }
        self.t += 1;
        let correction1 = 1.0 - BETA1.powi(self.t as i32);
        let correction2 = 1.0 - BETA2.powi(self.t as i32);
        let step = (learning_rate / correction1) as f32;
        let root2 = correction2.sqrt() as f32;
        let (b1, b2, eps) = (BETA1 as f32, BETA2 as f32, self.eps as f32);
        for (((p, g), m), v) in parameters.iter_mut().zip(gradient.iter()).zip(&mut self.m).zip(&mut self.v) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            // Moments that decay toward 0 (a dead unit's weights get no gradient) pass through
            // the subnormal floats, where each operation costs ~100 cycles: this loop was 61% of
            // a flat room run (perf). Flushed to 0 there, they change the step by < 1e-11 of eps.
            *m = if m.abs() < f32::MIN_POSITIVE { 0.0 } else { *m };
            *v = if *v < f32::MIN_POSITIVE { 0.0 } else { *v };
            *p -= step * *m / (v.sqrt() / root2 + eps);
        }
    }

    /// Adds the state to a checkpoint file (`adam.m`, `adam.v`, `adam.t`).
    pub fn write_to(&self, file: &mut super::tensors::TensorFile) {
        use super::tensors::Array;
        file.insert("adam.m", Array::f32(self.m.clone()));
        file.insert("adam.v", Array::f32(self.v.clone()));
        file.insert("adam.t", Array::i64(vec![self.t as i64]));
    }

    /// Restores the state from a checkpoint file written by [`Self::write_to`].
    pub fn read_from(&mut self, file: &super::tensors::TensorFile) -> Result<(), String> {
        let t = file.i64("adam.t")?.first().copied().unwrap_or(0);
        self.restore(file.f32("adam.m")?.to_vec(), file.f32("adam.v")?.to_vec(), t.max(0) as u64)
    }

    /// The state: first moments, second moments, updates taken.
    pub fn state(&self) -> (&[f32], &[f32], u64) {
        (&self.m, &self.v, self.t)
    }

    /// Restores a state from [`Self::state`]; `Err` when its size is not this optimizer's.
    pub fn restore(&mut self, m: Vec<f32>, v: Vec<f32>, t: u64) -> Result<(), String> {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return Err(format!(
                "Adam's state has {} and {} entries; the network has {} parameters",
                m.len(),
                v.len(),
                self.m.len()
            ));
        }
        (self.m, self.v, self.t) = (m, v, t);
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
        let mut x = [1.0f32, -2.0, 4.0];
        let mut adam = Adam::new(3, lr, max_norm);
        let (mut want, mut m, mut v) = ([1.0f64, -2.0, 4.0], [0.0f64; 3], [0.0f64; 3]);
        for t in 1..=3 {
            let mut gradient: Vec<f32> = (0..3).map(|i| 2.0 * c[i] as f32 * x[i]).collect();
            adam.step(&mut x, &mut gradient);
            let g: Vec<f64> = (0..3).map(|i| 2.0 * c[i] * want[i]).collect();
            let norm = g.iter().map(|g| g * g).sum::<f64>().sqrt();
            let scale = (max_norm / (norm + 1e-6)).min(1.0);
            assert_eq!(t == 1, scale < 1.0, "clipping only on the first step");
            for i in 0..3 {
                let g = g[i] * scale;
                m[i] = BETA1 * m[i] + (1.0 - BETA1) * g;
                v[i] = BETA2 * v[i] + (1.0 - BETA2) * g * g;
                let (c1, c2) = (1.0 - BETA1.powi(t), 1.0 - BETA2.powi(t));
                want[i] -= lr / c1 * m[i] / ((v[i]).sqrt() / c2.sqrt() + 1e-8);
            }
            for i in 0..3 {
                assert!((x[i] as f64 - want[i]).abs() < 1e-5, "step {t}: {x:?} vs {want:?}");
            }
        }
    }

    /// Regression: moments decaying through the subnormal floats made Adam 61% of a training
    /// run; they are flushed to 0 instead.
    #[test]
    fn decayed_moments_are_flushed_to_zero_not_left_subnormal() {
        let mut adam = Adam::new(2, 1e-3, 10.0);
        let mut p = [0.5f32, -0.5];
        adam.step(&mut p, &mut [1e-3, 1.0]);
        // v starts at 1e-9 and decays by 0.999 a step: below the smallest normal float after
        // ~66,600 steps, 0 only after ~83,000 without the flush.
        for _ in 0..75_000 {
            adam.step(&mut p, &mut [0.0, 1.0]);
        }
        let (m, v, _) = adam.state();
        assert!(m.iter().chain(v).all(|x| *x == 0.0 || x.is_normal()), "m {m:?} v {v:?}");
        assert_eq!(v[0], 0.0, "the first parameter's v decayed away");
    }

    #[test]
    fn a_restored_state_continues_the_same_steps() {
        let mut a = Adam::new(2, 0.01, 1.0);
        let mut p = [0.5f32, -0.5];
        a.step(&mut p, &mut [0.3, -2.0]);
        let (m, v, t) = a.state();
        let mut b = Adam::new(2, 0.01, 1.0);
        b.restore(m.to_vec(), v.to_vec(), t).unwrap();
        let mut q = p;
        a.step(&mut p, &mut [0.1, 0.2]);
        b.step(&mut q, &mut [0.1, 0.2]);
        assert_eq!(p, q);
        assert!(b.restore(vec![0.0], vec![0.0], 1).is_err());
    }
}
