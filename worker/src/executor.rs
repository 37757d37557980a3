//! The synchronous half of a worker: a task's scene and observation (built
//! once per task and cached), and the execution of a batch of actions in
//! parallel: simulate, render the view after with the gripper out, label by
//! the change in the depth embedding.

use actaim_encoder::{DepthEncoder, embedding_change};
use actaim_shards::{
    CameraParams, GripperPose, GroundTruth, Interaction, MAX_GRIPPER_POSES, TaskKey,
    TaskObservation, subsample_trajectory,
};
use actaim_sim::{Action, Framing, ObjectModel, Observation, Scene, execute, observe, render_view};
use glam::{Quat, Vec3};
use rayon::prelude::*;

use crate::error::Result;
use crate::settings::CampaignSettings;

/// Views fused into the TSDF during collection by default: all five (the
/// paper fuses multi-view depth for training; the test setting uses the
/// single view, which `single_view_tsdf` matches).
const TSDF_VIEWS: [usize; 5] = [0, 1, 2, 3, 4];

/// The pose of every shape the camera sees in `scene` (gripper out), bit
/// for bit (so that `-0.0` against `0.0` counts as a change: the render
/// must be the same, not merely equal in value).
fn poses_seen(scene: &Scene) -> Vec<[u32; 7]> {
    scene
        .render_scene(false)
        .items
        .iter()
        .map(|i| {
            let (t, q) = (i.world_from_shape.translation, i.world_from_shape.rotation);
            [t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f32::to_bits)
        })
        .collect()
}

/// Everything a worker keeps about one task.
pub struct TaskContext {
    /// The shard record's task key.
    pub key: TaskKey,
    model: ObjectModel,
    framing: Framing,
    state: u32,
    view: usize,
    /// The observation before any action.
    pub observation: Observation,
    /// Where every shape the camera sees stood before any action: an
    /// interaction that leaves them all where they were bit for bit sees
    /// `observation.depth` again, with no render and no forward pass.
    seen_before: Vec<[u32; 7]>,
    /// E(D0) and the encoder version it was computed with.
    code_before: Option<(u32, Vec<f32>)>,
}

/// One executed action, ready for the shard and the report.
pub struct Executed {
    /// The shard record.
    pub interaction: Interaction,
    /// Ground truth (evaluation only channel).
    pub ground_truth: GroundTruth,
    /// Whether a label was computed (an encoder exists).
    pub labeled: bool,
}

impl TaskContext {
    /// Builds the task's scene and observation.
    pub fn new(task: &actaim_proto::v1::Task, settings: &CampaignSettings) -> Result<Self> {
        let sim = &settings.worker.sim;
        let obs = &settings.worker.observe;
        let model = ObjectModel::of_object(
            settings.objects.as_ref(),
            &task.object,
            &task.category,
            task.instance,
            sim,
        )?;
        let framing = Framing::of(&model, sim, obs)?;
        let scene = Scene::new(&model, task.state, sim)?;
        let view = task.view as usize;
        let tsdf_views: &[usize] = if settings.worker.single_view_tsdf {
            &[view]
        } else {
            &TSDF_VIEWS
        };
        let observation = observe(&scene, &framing, view, tsdf_views, obs)?;
        let seen_before = poses_seen(&scene);
        Ok(Self {
            key: TaskKey {
                object: task.object.clone(),
                category: task.category.clone(),
                instance: task.instance,
                state: task.state,
                view: task.view,
            },
            model,
            framing,
            state: task.state,
            view,
            observation,
            seen_before,
            code_before: None,
        })
    }

    /// The shard's per-task record.
    pub fn shard_observation(&self) -> TaskObservation {
        TaskObservation {
            task: self.key.clone(),
            camera: CameraParams::from_camera(&self.observation.camera),
            depth_before: self.observation.depth.clone(),
            cloud: self.observation.cloud.clone(),
            tsdf: self.observation.tsdf.clone(),
        }
    }

    /// Visible points (x y z flattened) and the camera eye.
    pub fn points_and_eye(&self) -> (Vec<f32>, Vec<f32>) {
        let points = self
            .observation
            .cloud
            .points_world
            .iter()
            .flat_map(|p| p.to_array())
            .collect();
        (
            points,
            self.observation.camera.eye_world().to_array().to_vec(),
        )
    }

    /// Number of DoFs (for the label threshold).
    pub fn dof_count(&self) -> usize {
        self.model.dof_count()
    }

    /// Executes `actions` (id, 10 floats, round) in parallel on the current
    /// rayon pool, labeling with `encoder` when there is one.
    pub fn execute_batch(
        &mut self,
        actions: &[(u64, [f32; 10], u32)],
        lease_id: u64,
        encoder: Option<(u32, &DepthEncoder)>,
        settings: &CampaignSettings,
    ) -> Result<Vec<Executed>> {
        if let Some((version, enc)) = encoder
            && self.code_before.as_ref().is_none_or(|(v, _)| *v != version)
        {
            self.code_before = Some((version, enc.encode(&self.observation.depth)?));
        }
        let lambda = encoder.map_or(0.0, |(_, e)| {
            settings.threshold_for(self.dof_count(), e.description().change_unit)
        });
        let this = &*self;
        actions
            .par_iter()
            .map(|(id, values, round)| {
                this.execute_one(*id, values, *round, lease_id, encoder, lambda, settings)
            })
            .collect()
    }

    #[allow(clippy::too_many_arguments)]
    fn execute_one(
        &self,
        action_id: u64,
        values: &[f32; 10],
        round: u32,
        lease_id: u64,
        encoder: Option<(u32, &DepthEncoder)>,
        lambda: f32,
        settings: &CampaignSettings,
    ) -> Result<Executed> {
        let sim = &settings.worker.sim;
        let action = Action::from_vector(values);
        let mut scene = Scene::new(&self.model, self.state, sim)?;
        let before = scene.positions();
        let fractions_before = scene.fractions();
        // A rejected action (e.g. its start pose is inside the object) is
        // still a result: nothing moved.
        let (outcome, trajectory) = match execute(&mut scene, &action) {
            Ok(o) => {
                let poses: Vec<GripperPose> = o
                    .trajectory
                    .iter()
                    .map(|s| GripperPose {
                        t_s: s.t_s,
                        position_world: s.palm_position,
                        rotation_world: s.palm_rotation,
                        opening_m: s.opening_m,
                    })
                    .collect();
                (Some(o), subsample_trajectory(&poses, MAX_GRIPPER_POSES))
            }
            // A diverged episode is recorded like a rejected one (nothing
            // moved, the view before) rather than failing the batch: retried,
            // the same action would diverge again and the lease would loop.
            Err(e @ (actaim_sim::Error::InvalidAction(_) | actaim_sim::Error::Diverged { .. })) => {
                tracing::debug!(action_id, "rejected: {e}");
                (
                    None,
                    vec![GripperPose {
                        t_s: 0.0,
                        position_world: Vec3::from_slice(&values[4..7]),
                        rotation_world: Quat::from_slice(&values[0..4]).normalize(),
                        opening_m: 0.0,
                    }],
                )
            }
            Err(e) => return Err(e.into()),
        };
        // Most interactions move nothing (a miss, a slip, a rejected start):
        // the camera then sees exactly what it saw before, and rendering it
        // again and encoding it again would give back D0 and E(D0) bit for
        // bit, so both are reused.
        let unchanged = outcome.is_none() || poses_seen(&scene) == self.seen_before;
        let depth_after = if unchanged {
            self.observation.depth.clone()
        } else {
            render_view(
                &scene,
                &self.framing,
                self.view,
                &settings.worker.observe,
                false,
            )?
            .1
        };
        let (label, change, encoder_version) = match (encoder, &self.code_before) {
            (Some((version, enc)), Some((_, code0))) => {
                let change = if unchanged {
                    0.0
                } else {
                    embedding_change(code0, &enc.encode(&depth_after)?)
                };
                (change >= lambda, change, version)
            }
            _ => (false, 0.0, 0),
        };
        let after = outcome
            .as_ref()
            .map_or_else(|| before.clone(), |o| o.positions_after.clone());
        let fractions_after = outcome
            .as_ref()
            .map_or_else(|| fractions_before.clone(), |o| o.fractions_after.clone());
        let mode = outcome.as_ref().and_then(|o| o.mode).map(|m| {
            (
                m.dof as u32,
                m.direction == actaim_objects::Direction::Increase,
            )
        });
        Ok(Executed {
            interaction: Interaction {
                task_id: self.key.task_id(),
                action_index: action_id,
                lease_id,
                round,
                action: *values,
                label,
                embedding_change: change,
                encoder_version,
                depth_after,
                gripper_trajectory: trajectory,
            },
            ground_truth: GroundTruth {
                task_id: self.key.task_id(),
                action_index: action_id,
                positions_before: before,
                positions_after: after,
                fractions_before,
                fractions_after,
                mode,
            },
            labeled: encoder.is_some(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use actaim_encoder::EncoderDescription;
    use rand::SeedableRng;

    /// Reusing D0 and E(D0) for interactions that move nothing gives the
    /// shard exactly what rendering and encoding them would: the same depth
    /// bit for bit and the same change, on a mix of moved and unmoved ones.
    #[test]
    #[allow(clippy::unwrap_used)]
    fn an_unmoved_scene_reuses_the_view_before_exactly() {
        let settings = CampaignSettings::default();
        let task = actaim_proto::v1::Task {
            task_id: "storage_furniture_0/s1/v2".into(),
            object: "storage_furniture_0".into(),
            category: "storage_furniture".into(),
            instance: 0,
            state: 1,
            view: 2,
        };
        let mut ctx = TaskContext::new(&task, &settings).unwrap();
        let encoder =
            DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 3).unwrap();
        let (points, eye) = ctx.points_and_eye();
        let points: Vec<Vec3> = points.chunks_exact(3).map(Vec3::from_slice).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let actions: Vec<(u64, [f32; 10], u32)> = (0..40)
            .map(|i| {
                let a = actaim_sim::random_policy::random_action(
                    &points,
                    Vec3::from_slice(&eye),
                    &mut rng,
                )
                .unwrap();
                (i, a.to_vector(), 0)
            })
            .collect();
        let done = ctx
            .execute_batch(&actions, 1, Some((1, &encoder)), &settings)
            .unwrap();
        let code0 = encoder.encode(&ctx.observation.depth).unwrap();
        let (mut reused, mut rendered) = (0, 0);
        for ((_, values, _), e) in actions.iter().zip(&done) {
            let sim = &settings.worker.sim;
            let mut scene = Scene::new(&ctx.model, ctx.state, sim).unwrap();
            let expected = match execute(&mut scene, &Action::from_vector(values)) {
                Ok(_) => {
                    render_view(
                        &scene,
                        &ctx.framing,
                        ctx.view,
                        &settings.worker.observe,
                        false,
                    )
                    .unwrap()
                    .1
                }
                Err(_) => ctx.observation.depth.clone(),
            };
            let change = embedding_change(&code0, &encoder.encode(&expected).unwrap());
            let i = &e.interaction;
            assert_eq!(i.depth_after.depth_m.len(), expected.depth_m.len());
            let same_bits = i
                .depth_after
                .depth_m
                .iter()
                .zip(&expected.depth_m)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same_bits, "action {}: depth differs", i.action_index);
            assert_eq!(i.depth_after.label, expected.label);
            assert_eq!(
                i.embedding_change.to_bits(),
                change.to_bits(),
                "action {}",
                i.action_index
            );
            if change == 0.0 {
                reused += 1;
            } else {
                rendered += 1;
            }
        }
        assert!(
            reused > 0 && rendered > 0,
            "{reused} reused, {rendered} rendered"
        );
    }
}
