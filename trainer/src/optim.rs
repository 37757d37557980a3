//! Adam, with its state as named tensors so that a checkpoint holds it and
//! a resumed run continues from the moments where it stopped (tch's own
//! optimizer keeps its moments inside libtorch, out of reach of a
//! checkpoint). Optionally it keeps an exponential moving average of the
//! weights, the weights a run publishes: our runs are a few hundred steps
//! at a constant rate, and their last weights swing with the last
//! batches (README, Training).

use std::collections::BTreeMap;

use tch::{Kind, Tensor, nn::VarStore};

/// Adam over the trainable variables of a `VarStore`.
#[derive(Debug)]
pub struct Adam {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    /// Steps taken.
    pub step: i64,
    /// (name, parameter, first moment, second moment), by name.
    params: Vec<(String, Tensor, Tensor, Tensor)>,
    /// The weights' moving average, if kept.
    average: Option<Average>,
}

/// An exponential moving average of the parameters, one tensor per entry
/// of `Adam::params`, in the same order.
#[derive(Debug)]
struct Average {
    decay: f64,
    tensors: Vec<Tensor>,
    /// Inside [`Adam::with_average`]: the parameters hold the average and
    /// `tensors` the live weights.
    swapped: bool,
}

impl Adam {
    /// Adam with PyTorch's defaults (betas 0.9 / 0.999, eps 1e-8) over the
    /// variables of `vs` whose name does not start with one of `frozen`.
    pub fn new(vs: &VarStore, lr: f64, frozen: &[&str]) -> Self {
        let vars: BTreeMap<String, Tensor> = vs.variables().into_iter().collect();
        let params = vars
            .into_iter()
            .filter(|(name, t)| t.requires_grad() && !frozen.iter().any(|f| name.starts_with(f)))
            .map(|(name, t)| {
                let m = t.zeros_like().set_requires_grad(false);
                let v = t.zeros_like().set_requires_grad(false);
                (name, t, m, v)
            })
            .collect();
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            params,
            average: None,
        }
    }

    /// Keeps, beside the weights, their exponential moving average with
    /// `decay` per step (0: none), warmed up as
    /// `min(decay, (1 + t) / (10 + t))` at step t so that the first steps'
    /// weights do not linger. The average starts at the current weights.
    /// The warm-up stays under 0.995 until step 1,790, so in a shorter run
    /// (the main job's 1,168 steps) every decay from there up gives the
    /// same weights: half the average's weight lies on the last ~90 steps.
    pub fn averaging(mut self, decay: f64) -> Self {
        self.average = (decay > 0.0).then(|| Average {
            decay,
            tensors: self
                .params
                .iter()
                .map(|(_, p, _, _)| tch::no_grad(|| p.detach().copy()))
                .collect(),
            swapped: false,
        });
        self
    }

    /// Runs `f` with the parameters set to their average (the weights a
    /// checkpoint publishes and a validation pass scores), then puts the
    /// live weights back. Without an average, just `f`.
    pub fn with_average<T>(&mut self, f: impl FnOnce(&Self) -> T) -> T {
        self.swap_average();
        let out = f(self);
        self.swap_average();
        out
    }

    fn swap_average(&mut self) {
        let Some(avg) = &mut self.average else {
            return;
        };
        tch::no_grad(|| {
            for ((_, p, _, _), a) in self.params.iter_mut().zip(&mut avg.tensors) {
                let live = p.detach().copy();
                p.copy_(a);
                a.copy_(&live);
            }
        });
        avg.swapped = !avg.swapped;
    }

    /// The learning rate of the last and next steps.
    pub fn lr(&self) -> f64 {
        self.lr
    }

    /// Sets the learning rate of the next steps (see [`crate::schedule`]).
    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    /// Zeroes every gradient.
    pub fn zero_grad(&mut self) {
        for (_, p, _, _) in &mut self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
    }

    /// One update from the current gradients.
    pub fn step(&mut self) {
        self.step += 1;
        let t = self.step as f64;
        let bias1 = 1.0 - self.beta1.powf(t);
        let bias2 = 1.0 - self.beta2.powf(t);
        let step_size = self.lr / bias1;
        let bias2_sqrt = bias2.sqrt();
        tch::no_grad(|| {
            for (_, p, m, v) in &mut self.params {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                // In place and without temporaries but `denom`, as libtorch's
                // Adam: m <- lerp(m, g, 1 - b1); v <- b2 v + (1 - b2) g^2;
                // p <- p - lr/b1c * m / (sqrt(v)/sqrt(b2c) + eps).
                let _ = m.lerp_(&g, 1.0 - self.beta1);
                let _ = v.g_mul_scalar_(self.beta2 / (1.0 - self.beta2));
                let _ = v.addcmul_(&g, &g);
                let _ = v.g_mul_scalar_(1.0 - self.beta2);
                let mut denom = v.sqrt();
                let _ = denom.g_div_scalar_(bias2_sqrt);
                let _ = denom.g_add_scalar_(self.eps);
                let _ = denom.g_div_scalar_(-step_size);
                let _ = p.addcdiv_(m, &denom);
            }
            if let Some(avg) = &mut self.average {
                let d = avg.decay.min((1.0 + t) / (10.0 + t));
                for ((_, p, _, _), a) in self.params.iter().zip(&mut avg.tensors) {
                    let _ = a.g_mul_scalar_(d);
                    let _ = a.g_add_(&(p.detach() * (1.0 - d)));
                }
            }
        });
    }

    /// The state as named tensors (moments and the step), for checkpoints.
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.params.len() + 1);
        for (name, _, m, v) in &self.params {
            out.push((format!("adam.m.{name}"), m.shallow_clone()));
            out.push((format!("adam.v.{name}"), v.shallow_clone()));
        }
        out.push((
            "adam.step".into(),
            Tensor::from_slice(&[self.step]).to_kind(Kind::Int64),
        ));
        if let Some(avg) = &self.average {
            for ((name, p, _, _), a) in self.params.iter().zip(&avg.tensors) {
                let (live, mean) = if avg.swapped { (a, p) } else { (p, a) };
                out.push((format!("adam.live.{name}"), live.shallow_clone()));
                out.push((format!("adam.avg.{name}"), mean.shallow_clone()));
            }
        }
        out
    }

    /// Restores the state written by [`Adam::state`]; names it lacks are
    /// left at zero and reported.
    pub fn load_state(&mut self, tensors: &BTreeMap<String, Tensor>) -> Vec<String> {
        let mut missing = Vec::new();
        tch::no_grad(|| {
            for (name, _, m, v) in &mut self.params {
                match (
                    tensors.get(&format!("adam.m.{name}")),
                    tensors.get(&format!("adam.v.{name}")),
                ) {
                    (Some(tm), Some(tv)) if tm.size() == m.size() && tv.size() == v.size() => {
                        m.copy_(tm);
                        v.copy_(tv);
                    }
                    _ => missing.push(name.clone()),
                }
            }
        });
        if let Some(s) = tensors.get("adam.step") {
            self.step = s.int64_value(&[0]);
        }
        if let Some(avg) = &mut self.average {
            tch::no_grad(|| {
                for ((name, p, _, _), a) in self.params.iter_mut().zip(&mut avg.tensors) {
                    let (live, mean) = match (
                        tensors.get(&format!("adam.live.{name}")),
                        tensors.get(&format!("adam.avg.{name}")),
                    ) {
                        (Some(l), Some(m)) if l.size() == p.size() && m.size() == p.size() => {
                            (l, m)
                        }
                        // A checkpoint without an average: it starts at
                        // the weights loaded.
                        _ => {
                            missing.push(format!("average of {name}"));
                            a.copy_(p);
                            continue;
                        }
                    };
                    let (to_live, to_mean) = if avg.swapped { (a, p) } else { (p, a) };
                    to_live.copy_(live);
                    to_mean.copy_(mean);
                }
            });
        }
        missing
    }
}
