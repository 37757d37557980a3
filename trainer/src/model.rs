//! The ActAIM model (the paper's "Self-supervised model for interaction
//! discovery"): a CVAE mode selector over (E_D(D0), E_D(D1)) with latent z,
//! point features v_p (tri-plane or PointNet++), and three heads on (v_p, z):
//! the action critic Q(a | v_p, z), the point critic Q_p(p | v_p, z) and the
//! policy pi(R, F | p, v_p, z).
//!
//! Loss (public code): BCE(Q, y) + BCE(Q_p, y_p) + 5 (rotation + F) y +
//! 0.05 CVAE (KL + reconstruction), with y_p = max over N = 100 random (R, F) of
//! Q at that point.

use std::sync::Arc;

use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use crate::data::{Batch, TaskData};
use crate::geometry::{POINT_FEATURE_DIM, TriPlaneEncoder, rows_of_each_task, to_grid_coords};
use crate::pointnet::PointNetEncoder;

/// The mode latent's size (public code: 64).
pub const LATENT_DIM: i64 = 64;
/// Random (R, F) per point for the Q_p target (public code: 100).
pub const QP_SAMPLES: i64 = 100;
/// The policy loss weight (public code: 5).
pub const POLICY_WEIGHT: f64 = 5.0;
/// The CVAE's weight: its KL and reconstruction are sums over 64 and 128
/// dimensions, so unweighted they would drown the critics' BCE terms.
pub const CVAE_WEIGHT: f64 = 0.05;

/// Which point features the heads see.
///
/// The default is PointNet++: on the validation split (training objects
/// from views the campaign does not collect) it reached 46.6 / 42.1 % ssr
/// at seeds 1 and 2 against the tri-plane's 40.6 / 36.6 %, and it trains
/// 2-4x faster (README, Results). The paper's headline model is the
/// tri-plane one; here it is the ablation `actaim_triplane`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Backbone {
    /// ConvONet tri-plane features of the TSDF (the paper's ActAIM; our
    /// ablation).
    TriPlane,
    /// PointNet++ features of the point cloud (the paper's ActAIM-PN++
    /// ablation; our ActAIM and Where2Act baseline).
    #[default]
    PointNet,
}

/// A residual MLP: in -> hidden, `blocks` residual blocks, -> out.
#[derive(Debug)]
pub struct ResMlp {
    input: nn::Linear,
    blocks: Vec<(nn::Linear, nn::Linear)>,
    output: nn::Linear,
}

impl ResMlp {
    /// The MLP under `p`.
    pub fn new(p: &nn::Path, inputs: i64, hidden: i64, blocks: usize, outputs: i64) -> Self {
        Self {
            input: nn::linear(p / "input", inputs, hidden, Default::default()),
            blocks: (0..blocks)
                .map(|i| {
                    (
                        nn::linear(p / "blocks" / i / "a", hidden, hidden, Default::default()),
                        nn::linear(p / "blocks" / i / "b", hidden, hidden, Default::default()),
                    )
                })
                .collect(),
            output: nn::linear(p / "output", hidden, outputs, Default::default()),
        }
    }
}

impl ResMlp {
    /// The MLP over every pair (row of `a`, row of `c`), `[C * A, out]`
    /// (rows: `c`-major), for inputs `[a_i, c_j]`: the input layer is
    /// linear, so `W [a; c] + b = W_a a + (W_c c + b)` is summed from the
    /// two parts instead of materialising the `C * A` concatenated inputs
    /// (the same function; ~40 % of Q_p's work at hidden 64, and the
    /// memory traffic of the copies).
    pub fn forward_pairs(&self, a: &Tensor, c: &Tensor) -> Tensor {
        let fa = a.size()[1];
        let fc = c.size()[1];
        let w = &self.input.ws;
        let ha = a.matmul(&w.narrow(1, 0, fa).tr());
        let mut hc = c.matmul(&w.narrow(1, fa, fc).tr());
        if let Some(b) = &self.input.bs {
            hc += b;
        }
        let hidden = ha.size()[1];
        let mut h = (hc.unsqueeze(1) + ha.unsqueeze(0))
            .relu()
            .view([-1, hidden]);
        for (x, y) in &self.blocks {
            h = (&h + y.forward(&x.forward(&h).relu())).relu();
        }
        self.output.forward(&h)
    }
}

impl Module for ResMlp {
    fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = self.input.forward(x).relu();
        for (a, b) in &self.blocks {
            h = (&h + b.forward(&a.forward(&h).relu())).relu();
        }
        self.output.forward(&h)
    }
}

/// The CVAE mode selector.
#[derive(Debug)]
pub struct ModeSelector {
    posterior: ResMlp,
    decoder: ResMlp,
}

impl ModeSelector {
    fn new(p: &nn::Path, code: i64) -> Self {
        Self {
            posterior: ResMlp::new(&(p / "posterior"), 2 * code, 256, 1, 2 * LATENT_DIM),
            decoder: ResMlp::new(&(p / "decoder"), code + LATENT_DIM, 256, 1, code),
        }
    }

    /// (the heads' z, KL, reconstruction) for codes `[B, code]` before and
    /// after.
    ///
    /// The heads see the posterior's mean; only the CVAE's own decoder sees
    /// a sample (in training). Its KL keeps the posterior near N(0, I), so
    /// most of a sample's 64 dimensions are unit noise. Fed to the heads,
    /// that noise drowned them: after the main job's two epochs Q's BCE was
    /// 0.653 against a label entropy of 0.677 (a critic at chance), and on
    /// the validation split ActAIM reached 42.2 % ssr. With the mean, Q's
    /// BCE is 0.590, the held-out tasks' loss falls in the second epoch
    /// instead of rising, and validation ssr is 50.9 % at the latent scale
    /// 0.1 that suits the means (README, Training).
    pub fn encode(&self, e0: &Tensor, e1: &Tensor, train: bool) -> (Tensor, Tensor, Tensor) {
        let stats = self.posterior.forward(&Tensor::cat(&[e0, e1], 1));
        let mu = stats.narrow(1, 0, LATENT_DIM);
        let logvar = stats.narrow(1, LATENT_DIM, LATENT_DIM).clamp(-10.0, 10.0);
        let z = if train {
            &mu + (&logvar * 0.5).exp() * mu.randn_like()
        } else {
            mu.shallow_clone()
        };
        let kl = ((&mu * &mu) + logvar.exp() - &logvar - 1.0)
            .sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
            .mean(Kind::Float)
            * 0.5;
        let recon = self
            .decoder
            .forward(&Tensor::cat(&[e0, &z], 1))
            .sigmoid()
            .mse_loss(e1, tch::Reduction::None)
            .sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
            .mean(Kind::Float);
        (mu, kl, recon)
    }
}

/// The model's sizes and choices (stored with each checkpoint).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelConfig {
    /// Point features.
    pub backbone: Backbone,
    /// The depth code's size (the encoder's).
    pub code_dim: i64,
    /// Head widths (public code: 64).
    pub hidden: i64,
}

/// The whole model.
#[derive(Debug)]
pub struct ActAim {
    /// Sizes.
    pub config: ModelConfig,
    /// The CVAE.
    pub modes: ModeSelector,
    triplane: Option<TriPlaneEncoder>,
    pointnet: Option<PointNetEncoder>,
    q: ResMlp,
    q_point: ResMlp,
    policy: ResMlp,
}

/// The VarStore paths of the parts.
pub mod paths {
    /// The mode selector.
    pub const MODES: &str = "modes";
    /// The goal-conditional mode net (fine-tuning only).
    pub const GOAL: &str = "goal";
    /// The goal-cue heads (fine-tuning only).
    pub const CUE: &str = "goal_cue";
}

/// One batch's tensors.
#[derive(Debug)]
pub struct Inputs {
    /// Distinct tasks.
    pub tasks: Vec<Arc<TaskData>>,
    /// `[T, R, R, R]`.
    pub tsdf: Tensor,
    /// `[T, 3]`.
    pub origin: Tensor,
    /// `[T]`.
    pub voxel: Tensor,
    /// Voxels per side.
    pub resolution: i64,
    /// `[T, 1, H, W]` normalised depth before.
    pub depth_before: Tensor,
    /// `[B]` each sample's task.
    pub task_index: Tensor,
    /// `[B, 1, H, W]` normalised depth after.
    pub depth_after: Tensor,
    /// `[B, 10]`.
    pub actions: Tensor,
    /// `[B]` in {0, 1}.
    pub labels: Tensor,
}

/// Image height and width of a normalised image of `len` pixels (square).
fn side(len: usize) -> i64 {
    (len as f64).sqrt().round() as i64
}

impl Inputs {
    /// Tensors for the tasks alone (inference: no interaction yet).
    pub fn of_tasks(tasks: Vec<Arc<TaskData>>, device: Device) -> Self {
        let r = tasks.first().map_or(40, |t| t.resolution as i64);
        let s = tasks.first().map_or(1, |t| side(t.depth_before.len()));
        let tsdf: Vec<f32> = tasks.iter().flat_map(|t| t.tsdf.iter().copied()).collect();
        let origin: Vec<f32> = tasks.iter().flat_map(|t| t.tsdf_origin).collect();
        let voxel: Vec<f32> = tasks.iter().map(|t| t.voxel_m).collect();
        let before: Vec<f32> = tasks
            .iter()
            .flat_map(|t| t.depth_before.iter().copied())
            .collect();
        let n = tasks.len() as i64;
        Self {
            tsdf: Tensor::from_slice(&tsdf)
                .view([n, r, r, r])
                .to_device(device),
            origin: Tensor::from_slice(&origin).view([n, 3]).to_device(device),
            voxel: Tensor::from_slice(&voxel).to_device(device),
            resolution: r,
            depth_before: Tensor::from_slice(&before)
                .view([n, 1, s, s])
                .to_device(device),
            task_index: Tensor::zeros([0], (Kind::Int64, device)),
            depth_after: Tensor::zeros([0, 1, s, s], (Kind::Float, device)),
            actions: Tensor::zeros([0, 10], (Kind::Float, device)),
            labels: Tensor::zeros([0], (Kind::Float, device)),
            tasks,
        }
    }

    /// The same tensors, shared (libtorch's shallow copies).
    pub fn shallow_clone(&self) -> Self {
        Self {
            tasks: self.tasks.clone(),
            tsdf: self.tsdf.shallow_clone(),
            origin: self.origin.shallow_clone(),
            voxel: self.voxel.shallow_clone(),
            resolution: self.resolution,
            depth_before: self.depth_before.shallow_clone(),
            task_index: self.task_index.shallow_clone(),
            depth_after: self.depth_after.shallow_clone(),
            actions: self.actions.shallow_clone(),
            labels: self.labels.shallow_clone(),
        }
    }

    /// Tensors for a batch.
    pub fn of_batch(batch: &Batch, device: Device) -> Self {
        let mut inputs = Self::of_tasks(batch.tasks.clone(), device);
        let b = batch.len() as i64;
        let s = side(batch.depth_after.len() / batch.len().max(1));
        let actions: Vec<f32> = batch.actions.iter().flatten().copied().collect();
        inputs.task_index = Tensor::from_slice(&batch.task_index).to_device(device);
        inputs.depth_after = Tensor::from_slice(&batch.depth_after)
            .view([b, 1, s, s])
            .to_device(device);
        inputs.actions = Tensor::from_slice(&actions).view([b, 10]).to_device(device);
        inputs.labels = Tensor::from_slice(&batch.labels).to_device(device);
        inputs
    }
}

/// The loss terms of a batch.
#[derive(Debug)]
pub struct Losses {
    /// What is minimised.
    pub total: Tensor,
    /// BCE of Q against y.
    pub q: f64,
    /// BCE of Q_p against y_p.
    pub q_point: f64,
    /// Rotation + F on successes.
    pub policy: f64,
    /// The CVAE's KL.
    pub kl: f64,
    /// The CVAE's reconstruction.
    pub recon: f64,
    /// Q's accuracy at 0.5.
    pub accuracy: f64,
}

/// Random unit quaternions `[N, 4]` and directions `[N, 3]`.
pub fn random_rotations_and_directions(n: i64, device: Device) -> (Tensor, Tensor) {
    let q = Tensor::randn([n, 4], (Kind::Float, device));
    let f = Tensor::randn([n, 3], (Kind::Float, device));
    (normalize(&q), normalize(&f))
}

/// `x` with each row scaled to unit length.
pub fn normalize(x: &Tensor) -> Tensor {
    x / (x.norm_scalaropt_dim(2, [-1i64].as_slice(), true) + 1e-8)
}

/// The policy's loss: (1 - |R . R^|) + (F - F^)^2, averaged over the
/// successes (`y` = 1) of the predicted unit quaternions `pq` and
/// directions `pf` against the taken `quat` and `f`.
pub fn policy_loss(pq: &Tensor, pf: &Tensor, quat: &Tensor, f: &Tensor, y: &Tensor) -> Tensor {
    let rot = 1.0
        - (pq * quat)
            .sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
            .abs();
    let dir = (pf - f)
        .square()
        .sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
    let positives = y.sum(Kind::Float).clamp_min(1.0);
    let per_sample: Tensor = (rot + dir) * y;
    per_sample.sum(Kind::Float) / positives
}

impl ActAim {
    /// The model under `p`.
    pub fn new(p: &nn::Path, config: ModelConfig) -> Self {
        let (triplane, pointnet) = match config.backbone {
            Backbone::TriPlane => (Some(TriPlaneEncoder::new(&(p / "triplane"))), None),
            Backbone::PointNet => (None, Some(PointNetEncoder::new(&(p / "pointnet")))),
        };
        let head_in = POINT_FEATURE_DIM + LATENT_DIM;
        let h = config.hidden;
        Self {
            modes: ModeSelector::new(&(p / paths::MODES), config.code_dim),
            triplane,
            pointnet,
            q: ResMlp::new(&(p / "q"), head_in + 7, h, 4, 1),
            q_point: ResMlp::new(&(p / "q_point"), head_in, h, 2, 1),
            policy: ResMlp::new(&(p / "policy"), head_in + 3, h, 2, 7),
            config,
        }
    }

    /// Point features `[B, 96]` for points `[B, 3]`, row i of task
    /// `task_index[i]`.
    pub fn point_features(&self, inputs: &Inputs, task_index: &Tensor, points: &Tensor) -> Tensor {
        if let Some(tri) = &self.triplane {
            let planes = tri.planes(&inputs.tsdf);
            let grid = to_grid_coords(
                points,
                &inputs.origin.index_select(0, task_index),
                &inputs.voxel.index_select(0, task_index),
                inputs.resolution,
            );
            return TriPlaneEncoder::point_features(&planes, task_index, &grid);
        }
        let Some(pn) = &self.pointnet else {
            return Tensor::zeros(
                [points.size()[0], POINT_FEATURE_DIM],
                (Kind::Float, points.device()),
            );
        };
        let device = points.device();
        let mut out = Tensor::zeros([points.size()[0], POINT_FEATURE_DIM], (Kind::Float, device));
        let rows = rows_of_each_task(task_index, inputs.tasks.len());
        for (task, mine) in inputs.tasks.iter().zip(&rows) {
            if mine.is_empty() || task.cloud.is_empty() {
                continue;
            }
            let cloud: Vec<f32> = task.cloud.iter().flatten().copied().collect();
            let cloud = Tensor::from_slice(&cloud).view([-1, 3]).to_device(device);
            let feats = pn.encode(&cloud);
            let idx = Tensor::from_slice(mine).to_device(device);
            let f = pn.point_features(&feats, &points.index_select(0, &idx));
            out = out.index_copy(0, &idx, &f);
        }
        out
    }

    /// Q's logit for (v_p, z, quaternion, F).
    pub fn q_logit(&self, vp: &Tensor, z: &Tensor, quat: &Tensor, f: &Tensor) -> Tensor {
        self.q
            .forward(&Tensor::cat(&[vp, z, quat, f], 1))
            .squeeze_dim(1)
    }

    /// Q_p's logits of every point (`vp`: `[P, F]`) under each latent
    /// (`z`: `[M, L]`): `[M, P]`.
    pub fn q_point_logits_grid(&self, vp: &Tensor, z: &Tensor) -> Tensor {
        let (m, p) = (z.size()[0], vp.size()[0]);
        self.q_point.forward_pairs(vp, z).view([m, p])
    }

    /// Q_p's logit for (v_p, z).
    pub fn q_point_logit(&self, vp: &Tensor, z: &Tensor) -> Tensor {
        self.q_point
            .forward(&Tensor::cat(&[vp, z], 1))
            .squeeze_dim(1)
    }

    /// The policy's (unit quaternion, unit F) at point p (world) for (v_p, z).
    pub fn policy(&self, vp: &Tensor, z: &Tensor, p: &Tensor) -> (Tensor, Tensor) {
        let out = self.policy.forward(&Tensor::cat(&[vp, z, p], 1));
        (
            normalize(&out.narrow(1, 0, 4)),
            normalize(&out.narrow(1, 4, 3)),
        )
    }

    /// The losses of a batch given its codes before `[B, code]` and after
    /// `[B, code]` (from the frozen E_D) and the latent to use (`None`: the
    /// CVAE's posterior).
    pub fn losses(
        &self,
        inputs: &Inputs,
        e0: &Tensor,
        e1: &Tensor,
        z: Option<Tensor>,
        train: bool,
    ) -> Losses {
        let (z, kl, recon) = match z {
            Some(z) => {
                let zero = Tensor::zeros([], (Kind::Float, e0.device()));
                (z, zero.shallow_clone(), zero)
            }
            None => self.modes.encode(e0, e1, train),
        };
        let a = &inputs.actions;
        let (quat, point, f) = (a.narrow(1, 0, 4), a.narrow(1, 4, 3), a.narrow(1, 7, 3));
        let quat = normalize(&quat);
        let f = normalize(&f);
        let y = &inputs.labels;
        let vp = self.point_features(inputs, &inputs.task_index, &point);
        let q = self.q_logit(&vp, &z, &quat, &f);
        let q_loss =
            q.binary_cross_entropy_with_logits::<Tensor>(y, None, None, tch::Reduction::Mean);
        // y_p: the best of QP_SAMPLES random (R, F) at the point, under Q.
        let b = vp.size()[0];
        let y_p = tch::no_grad(|| {
            let (rq, rf) = random_rotations_and_directions(b * QP_SAMPLES, vp.device());
            let vp_r = vp.detach().repeat_interleave_self_int(QP_SAMPLES, 0, None);
            let z_r = z.detach().repeat_interleave_self_int(QP_SAMPLES, 0, None);
            self.q_logit(&vp_r, &z_r, &rq, &rf)
                .sigmoid()
                .view([b, QP_SAMPLES])
                .amax([1i64].as_slice(), false)
        });
        let qp = self.q_point_logit(&vp, &z);
        let qp_loss =
            qp.binary_cross_entropy_with_logits::<Tensor>(&y_p, None, None, tch::Reduction::Mean);
        let (pq, pf) = self.policy(&vp, &z, &point);
        let policy_loss = policy_loss(&pq, &pf, &quat, &f, y);
        let total =
            &q_loss + &qp_loss + &policy_loss * POLICY_WEIGHT + (&kl + &recon) * CVAE_WEIGHT;
        let accuracy = q
            .ge(0.0)
            .to_kind(Kind::Float)
            .eq_tensor(y)
            .to_kind(Kind::Float)
            .mean(Kind::Float)
            .double_value(&[]);
        Losses {
            q: q_loss.double_value(&[]),
            q_point: qp_loss.double_value(&[]),
            policy: policy_loss.double_value(&[]),
            kl: kl.double_value(&[]),
            recon: recon.double_value(&[]),
            accuracy,
            total,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_give_the_mlp_of_the_concatenated_inputs() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let mlp = ResMlp::new(&vs.root(), 5 + 3, 16, 2, 1);
        let a = Tensor::randn([7, 5], (Kind::Float, Device::Cpu));
        let c = Tensor::randn([4, 3], (Kind::Float, Device::Cpu));
        let pairs = tch::no_grad(|| mlp.forward_pairs(&a, &c));
        // Rows c-major: pair (j, i) is row j * 7 + i.
        let cat = Tensor::cat(
            &[a.repeat([4, 1]), c.repeat_interleave_self_int(7, 0, None)],
            1,
        );
        let direct = tch::no_grad(|| mlp.forward(&cat));
        let diff = (pairs - direct).abs().max().double_value(&[]);
        assert!(diff < 1e-5, "{diff}");
    }
}
