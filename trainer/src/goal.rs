//! Goal-conditional inference (the paper's section of that name): the mode
//! selector's generative input is replaced by a deterministic goal-
//! conditional one, z = f(E_D(D0), E_D(goal)), fine-tuned with the action
//! predictor frozen on the collected (D0, D1) pairs, plus negatives: each
//! success paired with another interaction's final observation of a
//! different mode, label 0 (the public code's augmentation).
//!
//! Modes are not known (no ground truth in training): "a different mode"
//! is a success of the same task whose embedding change points the other
//! way (cosine < 0), as the public code's clustering of embedding changes.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::model::{Inputs, LATENT_DIM, ResMlp};

/// f(E_D(D0), E_D(goal)) -> z.
#[derive(Debug)]
pub struct GoalNet {
    net: ResMlp,
}

impl GoalNet {
    /// The net under `p`.
    pub fn new(p: &nn::Path, code: i64) -> Self {
        Self {
            net: ResMlp::new(p, 2 * code, 256, 2, LATENT_DIM),
        }
    }

    /// z for codes before and goal, `[B, code]` each.
    pub fn forward(&self, e0: &Tensor, goal: &Tensor) -> Tensor {
        self.net.forward(&Tensor::cat(&[e0, goal], 1))
    }
}

/// The batch with one negative row per success that has an opposite-mode
/// partner in the batch: (augmented inputs, codes before, goal codes).
pub fn with_negatives(inputs: &Inputs, e0: &Tensor, e1: &Tensor) -> (Inputs, Tensor, Tensor) {
    let labels: Vec<f32> =
        Vec::<f32>::try_from(inputs.labels.to_device(tch::Device::Cpu)).unwrap_or_default();
    let tasks: Vec<i64> =
        Vec::<i64>::try_from(inputs.task_index.to_device(tch::Device::Cpu)).unwrap_or_default();
    let change = (e1 - e0).to_device(tch::Device::Cpu);
    let norm = change.norm_scalaropt_dim(2, [1i64].as_slice(), true) + 1e-8;
    let unit = &change / norm;
    let cos = unit.matmul(&unit.transpose(0, 1));
    let cos: Vec<Vec<f32>> = Vec::<Vec<f32>>::try_from(cos).unwrap_or_default();
    let mut rows = Vec::new();
    let mut partners = Vec::new();
    for i in 0..labels.len() {
        if labels[i] < 0.5 {
            continue;
        }
        let best = (0..labels.len())
            .filter(|&j| j != i && labels[j] > 0.5 && tasks[j] == tasks[i])
            .min_by(|&a, &b| cos[i][a].total_cmp(&cos[i][b]));
        if let Some(j) = best
            && cos[i][j] < 0.0
        {
            rows.push(i as i64);
            partners.push(j as i64);
        }
    }
    let device = inputs.labels.device();
    let n = labels.len() as i64;
    let idx = Tensor::cat(
        &[
            Tensor::arange(n, (Kind::Int64, device)),
            Tensor::from_slice(&rows).to_device(device),
        ],
        0,
    );
    let goal_idx = Tensor::cat(
        &[
            Tensor::arange(n, (Kind::Int64, device)),
            Tensor::from_slice(&partners).to_device(device),
        ],
        0,
    );
    let labels = Tensor::cat(
        &[
            inputs.labels.shallow_clone(),
            Tensor::zeros([rows.len() as i64], (Kind::Float, device)),
        ],
        0,
    );
    let aug = Inputs {
        task_index: inputs.task_index.index_select(0, &idx),
        depth_after: inputs.depth_after.index_select(0, &goal_idx),
        actions: inputs.actions.index_select(0, &idx),
        labels,
        ..inputs.shallow_clone()
    };
    (aug, e0.index_select(0, &idx), e1.index_select(0, &goal_idx))
}
