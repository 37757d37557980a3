//! Goal-cue heads: the goal-conditional model's point critic, critic and
//! policy, reading beside (v_p, z) what the goal image shows at the point.
//!
//! Why: the goal's latent z hardly tells the heads which way to move. The
//! two latents of one observation's opposite modes have cosine 0.85 (the
//! depth code's change is small beside the code), so a goal that opens is
//! answered with the common closing motion (README, Results). The goal
//! image itself says it plainly where the part moves: seen from the same
//! camera, a drawer front that comes out is nearer, one pushed in is
//! farther. The cue is that change of the normalised depth in a small
//! window around the point's pixel; the heads learn from it, in the goal
//! fine-tuning, by hindsight: every labeled interaction of a task beside
//! every success of the same task as its goal, labeled by whether it made
//! that success's change (its own image change along the goal's, by
//! cosine) or not. No ground truth: only the two depth images.

use rand::Rng;
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use crate::data::TaskData;
use crate::geometry::POINT_FEATURE_DIM;
use crate::model::{LATENT_DIM, QP_SAMPLES, ResMlp, normalize, policy_loss};

/// The window's side in samples.
const CUE_SIDE: i64 = 7;
/// Pixels between the window's samples (at 128 x 128, about 13 px in all).
const CUE_STRIDE: i64 = 2;
/// Values per point.
pub const CUE_DIM: i64 = CUE_SIDE * CUE_SIDE;
/// Nearness change to the heads' input: 1 is 4 cm at the 4 m far clip.
const CUE_SCALE: f32 = 100.0;
/// The cue's range: a part that appears or vanishes is one far move.
const CUE_CLAMP: f32 = 4.0;
/// Two successes made the same change when their image changes have at
/// least this cosine; they are of opposite modes below 0 (between, the
/// pair is left out).
const SAME_CHANGE: f64 = 0.5;

/// The cue of each of `points` (world) for reaching `goal` (normalised like
/// the task's `depth_before`, `H*W`), `points.len() * CUE_DIM` values: the
/// goal's depth change around the point's pixel, nearer positive. Zeros
/// for a point outside the image or a goal of another size.
pub fn cues(task: &TaskData, goal: &[f32], points: &[[f32; 3]]) -> Vec<f32> {
    let (w, h) = (task.camera.width as i64, task.camera.height as i64);
    let mut out = vec![0.0; points.len() * CUE_DIM as usize];
    let size = (w * h) as usize;
    if goal.len() != size || task.depth_before.len() != size {
        return out;
    }
    let half = CUE_SIDE / 2;
    for (k, p) in points.iter().enumerate() {
        let Some((u, v, _)) = task.camera.project(glam::Vec3::from_array(*p)) else {
            continue;
        };
        let Some((u, v)) = task.camera.pixel_of(u, v) else {
            continue;
        };
        let row = &mut out[k * CUE_DIM as usize..(k + 1) * CUE_DIM as usize];
        for dy in -half..=half {
            for dx in -half..=half {
                let y = (i64::from(v) + dy * CUE_STRIDE).clamp(0, h - 1);
                let x = (i64::from(u) + dx * CUE_STRIDE).clamp(0, w - 1);
                let i = (y * w + x) as usize;
                let change = (goal[i] - task.depth_before[i]) * CUE_SCALE;
                row[((dy + half) * CUE_SIDE + dx + half) as usize] =
                    change.clamp(-CUE_CLAMP, CUE_CLAMP);
            }
        }
    }
    out
}

/// Q, Q_p and the policy of the goal-conditional model, each reading the
/// cue beside the model's inputs.
#[derive(Debug)]
pub struct CueHeads {
    q: ResMlp,
    q_point: ResMlp,
    policy: ResMlp,
}

/// One pair: interaction `action` (a batch row) toward the goal image of
/// success `goal` (a row of the same task), and whether it reached it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// The interaction's row.
    pub action: usize,
    /// The goal's row.
    pub goal: usize,
    /// 1 if the interaction made the goal's change.
    pub label: f32,
}

/// The hindsight pairs of a batch: every success toward its own outcome
/// (1), every interaction of a task toward another success of it: a
/// failure 0, a success 1 if its image change is along the goal's (cosine
/// at least [`SAME_CHANGE`]), 0 if against it, left out between.
/// `changes[i]` is row i's image change (after - before), `tasks[i]` its
/// task, `labels[i]` its label.
pub fn pairs(changes: &[Vec<f32>], tasks: &[i64], labels: &[f32]) -> Vec<Pair> {
    let norm = |a: &[f32]| a.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let norms: Vec<f64> = changes.iter().map(|c| norm(c)).collect();
    let cosine = |i: usize, j: usize| {
        let dot: f64 = changes[i]
            .iter()
            .zip(&changes[j])
            .map(|(a, b)| f64::from(*a) * f64::from(*b))
            .sum();
        dot / (norms[i] * norms[j]).max(1e-12)
    };
    let mut out = Vec::new();
    for goal in 0..labels.len() {
        if labels[goal] < 0.5 {
            continue;
        }
        for action in 0..labels.len() {
            if tasks[action] != tasks[goal] {
                continue;
            }
            let label = if action == goal {
                Some(1.0)
            } else if labels[action] < 0.5 {
                Some(0.0)
            } else {
                let c = cosine(action, goal);
                if c >= SAME_CHANGE {
                    Some(1.0)
                } else if c < 0.0 {
                    Some(0.0)
                } else {
                    None
                }
            };
            if let Some(label) = label {
                out.push(Pair {
                    action,
                    goal,
                    label,
                });
            }
        }
    }
    out
}

/// The cue heads' loss terms.
#[derive(Debug)]
pub struct CueLosses {
    /// What is minimised.
    pub total: Tensor,
    /// Pairs seen.
    pub pairs: usize,
    /// Q's accuracy at 0.5 on them.
    pub accuracy: f64,
}

impl CueHeads {
    /// The heads under `p`, `hidden` wide like the model's.
    pub fn new(p: &nn::Path, hidden: i64) -> Self {
        let inputs = POINT_FEATURE_DIM + LATENT_DIM + CUE_DIM;
        Self {
            q: ResMlp::new(&(p / "q"), inputs + 7, hidden, 4, 1),
            q_point: ResMlp::new(&(p / "q_point"), inputs, hidden, 2, 1),
            policy: ResMlp::new(&(p / "policy"), inputs + 3, hidden, 2, 7),
        }
    }

    /// Q's logit for (v_p, z, cue, quaternion, F).
    pub fn q_logit(&self, vp: &Tensor, z: &Tensor, cue: &Tensor, q: &Tensor, f: &Tensor) -> Tensor {
        self.q
            .forward(&Tensor::cat(&[vp, z, cue, q, f], 1))
            .squeeze_dim(1)
    }

    /// Q_p's logit for (v_p, z, cue).
    pub fn q_point_logit(&self, vp: &Tensor, z: &Tensor, cue: &Tensor) -> Tensor {
        self.q_point
            .forward(&Tensor::cat(&[vp, z, cue], 1))
            .squeeze_dim(1)
    }

    /// The policy's (unit quaternion, unit F) at point p for (v_p, z, cue).
    pub fn policy(&self, vp: &Tensor, z: &Tensor, cue: &Tensor, p: &Tensor) -> (Tensor, Tensor) {
        let out = self.policy.forward(&Tensor::cat(&[vp, z, cue, p], 1));
        (
            normalize(&out.narrow(1, 0, 4)),
            normalize(&out.narrow(1, 4, 3)),
        )
    }

    /// The losses over `pairs`: BCE(Q), BCE(Q_p) against the best of
    /// [`QP_SAMPLES`] random (R, F) under Q, and the policy's on the
    /// reached pairs, weighted as the model's. `vp` are the rows' point
    /// features and `z` their goal latents (both detached: only the heads
    /// learn here), `actions` `[B, 10]`, `cue` `[pairs, CUE_DIM]`; the
    /// random actions come from `rng`, so the goal net's own draws are
    /// what they were without these heads.
    pub fn losses<R: Rng + ?Sized>(
        &self,
        vp: &Tensor,
        z: &Tensor,
        actions: &Tensor,
        pairs: &[Pair],
        cue: &Tensor,
        rng: &mut R,
    ) -> CueLosses {
        let device = vp.device();
        let index = |f: fn(&Pair) -> usize| {
            let rows: Vec<i64> = pairs.iter().map(|p| f(p) as i64).collect();
            Tensor::from_slice(&rows).to_device(device)
        };
        let (act, goal) = (index(|p| p.action), index(|p| p.goal));
        let labels: Vec<f32> = pairs.iter().map(|p| p.label).collect();
        let y = Tensor::from_slice(&labels).to_device(device);
        let vp = vp.index_select(0, &act);
        let z = z.index_select(0, &goal);
        let a = actions.index_select(0, &act);
        let (quat, point, f) = (
            normalize(&a.narrow(1, 0, 4)),
            a.narrow(1, 4, 3),
            normalize(&a.narrow(1, 7, 3)),
        );
        let q = self.q_logit(&vp, &z, cue, &quat, &f);
        let q_loss =
            q.binary_cross_entropy_with_logits::<Tensor>(&y, None, None, tch::Reduction::Mean);
        let b = pairs.len() as i64;
        let y_p = tch::no_grad(|| {
            let (rq, rf) = random_actions(b * QP_SAMPLES, rng, device);
            let rep = |t: &Tensor| t.repeat_interleave_self_int(QP_SAMPLES, 0, None);
            self.q_logit(&rep(&vp), &rep(&z), &rep(cue), &rq, &rf)
                .sigmoid()
                .view([b, QP_SAMPLES])
                .amax([1i64].as_slice(), false)
        });
        let qp = self.q_point_logit(&vp, &z, cue);
        let qp_loss =
            qp.binary_cross_entropy_with_logits::<Tensor>(&y_p, None, None, tch::Reduction::Mean);
        let (pq, pf) = self.policy(&vp, &z, cue, &point);
        let policy = policy_loss(&pq, &pf, &quat, &f, &y);
        let accuracy = q
            .ge(0.0)
            .to_kind(Kind::Float)
            .eq_tensor(&y)
            .to_kind(Kind::Float)
            .mean(Kind::Float)
            .double_value(&[]);
        CueLosses {
            total: q_loss + qp_loss + policy * crate::model::POLICY_WEIGHT,
            pairs: pairs.len(),
            accuracy,
        }
    }
}

/// `n` random unit quaternions and unit directions from `rng`.
fn random_actions<R: Rng + ?Sized>(n: i64, rng: &mut R, device: Device) -> (Tensor, Tensor) {
    let mut normal = |len: i64| -> Tensor {
        let v: Vec<f32> = (0..len)
            .map(|_| crate::propose::standard_normal(rng))
            .collect();
        Tensor::from_slice(&v).to_device(device)
    };
    let q = normal(n * 4).view([n, 4]);
    let f = normal(n * 3).view([n, 3]);
    (normalize(&q), normalize(&f))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// A task seen by a 16 x 16 camera at (0, 0, 2) looking at the origin,
    /// a wall at 1 m filling the image.
    fn wall_task() -> TaskData {
        let camera = actaim_camera::Camera::look_at(
            glam::Vec3::new(0.0, 0.0, 2.0),
            glam::Vec3::ZERO,
            glam::Vec3::Y,
            16,
            16,
            1.0,
        )
        .unwrap();
        TaskData {
            task_id: "wall".into(),
            tsdf: Vec::new(),
            resolution: 0,
            tsdf_origin: [0.0; 3],
            voxel_m: 0.0,
            cloud: Vec::new(),
            depth_before: vec![0.75; 256],
            camera,
        }
    }

    #[test]
    fn the_cue_is_the_goals_change_around_the_points_pixel_nearer_positive() {
        let task = wall_task();
        // In the goal, the image's left half came 2 cm nearer (nearness
        // +0.005 at the 4 m far clip) and its right half went as far away.
        let goal: Vec<f32> = (0..256)
            .map(|i| if i % 16 < 8 { 0.755 } else { 0.745 })
            .collect();
        let left = [-0.3, 0.0, 1.0];
        let right = [0.3, 0.0, 1.0];
        let behind = [0.0, 0.0, 3.0];
        let c = cues(&task, &goal, &[left, right, behind]);
        let n = CUE_DIM as usize;
        let centre = n / 2;
        assert!((c[centre] - 0.5).abs() < 1e-3, "{}", c[centre]);
        assert!((c[n + centre] + 0.5).abs() < 1e-3, "{}", c[n + centre]);
        assert!(
            c[2 * n..].iter().all(|v| *v == 0.0),
            "behind the camera: no cue"
        );
        // A goal of another size gives no cue at all.
        assert!(cues(&task, &goal[..100], &[left]).iter().all(|v| *v == 0.0));
    }

    #[test]
    fn pairs_follow_the_image_changes_of_one_task() {
        // Rows 0-2 of task 0: 0 and 1 open (the same change), 2 closes;
        // row 3 failed; row 4 is of another task.
        let changes = vec![
            vec![1.0, 1.0, 0.0],
            vec![1.0, 0.8, 0.0],
            vec![-1.0, -1.0, 0.0],
            vec![0.0, 0.0, 0.0],
            vec![1.0, 1.0, 0.0],
        ];
        let tasks = [0, 0, 0, 0, 1];
        let labels = [1.0, 1.0, 1.0, 0.0, 1.0];
        let got = pairs(&changes, &tasks, &labels);
        let label = |action, goal| {
            got.iter()
                .find(|p| p.action == action && p.goal == goal)
                .map(|p| p.label)
        };
        assert_eq!(label(0, 0), Some(1.0));
        assert_eq!(label(1, 0), Some(1.0), "the same change");
        assert_eq!(label(2, 0), Some(0.0), "the opposite change");
        assert_eq!(label(3, 0), Some(0.0), "a failure");
        assert_eq!(label(4, 0), None, "another task");
        assert_eq!(label(0, 3), None, "a failure is no goal");
        assert_eq!(got.len(), 3 * 4 + 1);
    }
}
