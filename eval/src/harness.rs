//! The harness: for every test observation, each method proposes N
//! interactions from the single-view observation, and each is executed in
//! a fresh simulated scene. Proposals run on libtorch's threads, the
//! simulations in parallel on rayon's; every draw comes from a generator
//! seeded by (seed, observation, method), so results are deterministic.

use std::sync::Arc;

use actaim_encoder::{InputSpec, preprocess};
use actaim_objects::modes::{Direction, Mode, achieved_mode, all_modes, feasible_modes};
use actaim_shards::{CameraParams, TaskKey, TaskObservation};
use actaim_sim::{
    Action, ActionError, Framing, ObjectModel, ObserveConfig, Scene, SimConfig, execute, observe,
    render_view,
};
use actaim_trainer::data::TaskData;
use actaim_trainer::propose::ProposalSettings;
use actaim_trainer::train::LoadedModel;
use actaim_trainer::where2act::Primitive;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::Tensor;

use crate::error::{Error, Result};
use crate::goal_image::{MIN_REGION_POINTS, changed_points};
use crate::outcome::{
    GoalMotion, GoalOutcomes, GoalTask, ObservationKey, ObservationOutcomes, PointScores,
    TEST_SPLITS,
};
use crate::testset::{TestSelection, test_observations};

/// How the evaluation runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EvalConfig {
    /// Proposals per observation and method (Table I; the paper: 100).
    pub proposals: usize,
    /// Proposals per observation, goal and method (Table II).
    pub goal_proposals: usize,
    /// Seeds every draw.
    pub seed: u64,
    /// Which observations.
    pub selection: TestSelection,
    /// How far a goal moves its DoF from the start, as a share of its range
    /// (clamped to the range).
    pub goal_step: f32,
    /// Observations whose Q_p is kept for the heatmaps (Fig. 4).
    pub heatmaps: usize,
    /// Physics and primitive (the campaign's).
    pub sim: SimConfig,
    /// Camera, TSDF, point cloud (the campaign's).
    pub observe: ObserveConfig,
    /// How ActAIM's (and its ablation's) proposals are drawn (chosen on
    /// the validation split).
    pub proposal: ProposalSettings,
    /// How the goal model's are (Table II; its own choice on the
    /// validation split: one goal latent per observation, so only the top
    /// fraction applies).
    pub goal_proposal: ProposalSettings,
    /// How the Where2Act-style baseline's are (its own choice on the
    /// validation split; its latents are its primitives' codes, so only
    /// the top fraction applies).
    pub where2act_proposal: ProposalSettings,
    /// The goal region (Table II, ActAIM's goal model): its proposals'
    /// points are drawn from the visible points whose surface the goal
    /// image shows moved by more than this (m), seen from the same camera
    /// (see [`changed_points`]); 0: from every visible point. Outcomes
    /// files from before it was there read as 0, which they were.
    #[serde(default = "no_goal_region")]
    pub goal_region_m: f32,
    /// The goal region for the Where2Act-style baseline's goal proposals
    /// too (off by default: the paper's baseline sees no goal; `actaim
    /// tune --where2act-goal-region` measures what it would gain).
    #[serde(default)]
    pub where2act_goal_region: bool,
    /// The goal model's proposals from its goal-cue heads, which read the
    /// goal image at each point (`actaim_trainer::goal_cue`), where its
    /// goal run trained them; off: from the model's own heads, as before
    /// them (and as outcomes files from before them read).
    #[serde(default)]
    pub goal_cue: bool,
}

/// The default goal region: the best mean goal success of `actaim tune`
/// on the validation split over 0 / 0.01 / 0.02 / 0.05 (README,
/// Evaluation).
pub const GOAL_REGION_M: f32 = 0.02;

fn no_goal_region() -> f32 {
    0.0
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            proposals: 100,
            goal_proposals: 100,
            seed: 0,
            selection: TestSelection::default(),
            goal_step: 0.3,
            heatmaps: 4,
            sim: SimConfig::default(),
            observe: ObserveConfig::default(),
            proposal: ProposalSettings::default(),
            goal_proposal: ProposalSettings::goal(),
            where2act_proposal: ProposalSettings::where2act(),
            goal_region_m: GOAL_REGION_M,
            where2act_goal_region: false,
            goal_cue: true,
        }
    }
}

impl EvalConfig {
    /// How each method's proposals are drawn, one line per method, for
    /// the report.
    pub fn proposal_lines(&self) -> Vec<String> {
        let p = &self.proposal;
        let region = |on: bool| {
            if on && self.goal_region_m > 0.0 {
                format!(", goal region {} m", self.goal_region_m)
            } else {
                String::new()
            }
        };
        vec![
            format!(
                "ActAIM proposals: top fraction {}, latent scale {}, latent candidates {}, \
                 action candidates {}",
                p.top_fraction, p.latent_scale, p.latent_candidates, p.action_candidates
            ),
            format!(
                "goal model (Table II): {} proposals per goal, top fraction {}{}{}",
                self.goal_proposals,
                self.goal_proposal.top_fraction,
                region(true),
                if self.goal_cue {
                    ", goal-cue heads where trained"
                } else {
                    ""
                }
            ),
            format!(
                "Where2Act-style baseline: top fraction {}{}",
                self.where2act_proposal.top_fraction,
                region(self.where2act_goal_region)
            ),
        ]
    }
}

/// The trained models to evaluate; a missing one is left out of the tables.
#[derive(Default)]
pub struct Models {
    /// ActAIM (PointNet++ point features).
    pub actaim: Option<LoadedModel>,
    /// ActAIM with the paper's tri-plane features (the ablation).
    pub actaim_triplane: Option<LoadedModel>,
    /// The Where2Act-style baseline.
    pub where2act: Option<LoadedModel>,
    /// ActAIM fine-tuned for goals (Table II).
    pub goal: Option<LoadedModel>,
    /// Leaves the random baseline out (its outcomes do not depend on the
    /// proposal settings, so a sweep over them scores it once).
    pub without_random: bool,
}

/// Everything the harness measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalResults {
    /// Table I's outcomes, per observation and method.
    pub table1: Vec<ObservationOutcomes>,
    /// Table II's outcomes, per observation, goal and method.
    pub table2: Vec<GoalOutcomes>,
    /// Q_p heatmaps of a few observations (ActAIM, one prior z each).
    pub point_scores: Vec<PointScores>,
}

/// Where the evaluation's time goes (logged at the end).
#[derive(Default)]
struct Timings {
    observe: std::time::Duration,
    propose: std::time::Duration,
    simulate: std::time::Duration,
    episodes: usize,
}

impl Timings {
    fn time<T>(slot: &mut std::time::Duration, f: impl FnOnce() -> T) -> T {
        let start = std::time::Instant::now();
        let out = f();
        *slot += start.elapsed();
        out
    }
}

/// One observation, built in simulation.
struct Observed {
    model: ObjectModel,
    framing: Framing,
    state: u32,
    view: usize,
    observation: actaim_sim::Observation,
    fractions: Vec<f32>,
    gt_modes: Vec<Mode>,
}

fn rng_for(seed: u64, key: &ObservationKey, what: &str) -> ChaCha8Rng {
    let id = format!("{}/s{}/v{}/{what}", key.object, key.state, key.view);
    ChaCha8Rng::seed_from_u64(seed ^ actaim_objects::stable_hash(&id))
}

fn observe_key(key: &ObservationKey, config: &EvalConfig) -> Result<Observed> {
    let folder = config.selection.objects.as_ref().map(|f| &f.source);
    let model = ObjectModel::of_object(
        folder,
        &key.object,
        key.category.as_str(),
        key.instance,
        &config.sim,
    )?;
    let framing = Framing::of(&model, &config.sim, &config.observe)?;
    let scene = Scene::new(&model, key.state, &config.sim)?;
    let view = key.view as usize;
    // The test setting: depth, cloud and TSDF from this one view.
    let observation = observe(&scene, &framing, view, &[view], &config.observe)?;
    let fractions = scene.fractions();
    Ok(Observed {
        gt_modes: feasible_modes(&fractions),
        fractions,
        model,
        framing,
        state: key.state,
        view,
        observation,
    })
}

fn task_data(key: &ObservationKey, o: &Observed, input: &InputSpec) -> Result<Arc<TaskData>> {
    let task = TaskKey {
        object: key.object.clone(),
        category: key.category.to_string(),
        instance: key.instance,
        state: key.state,
        view: key.view,
    };
    let obs = TaskObservation {
        camera: CameraParams::from_camera(&o.observation.camera),
        depth_before: o.observation.depth.clone(),
        cloud: o.observation.cloud.clone(),
        tsdf: o.observation.tsdf.clone(),
        task: task.clone(),
    };
    Ok(Arc::new(TaskData::from_observation(
        &task.task_id(),
        &obs,
        input,
    )?))
}

/// What one executed proposal did: the mode it achieved and how each DoF
/// moved (fractions of its range; `None` when the gripper could not start
/// or the proposal was not valid).
#[derive(Clone, Debug, Default)]
struct Executed {
    mode: Option<Mode>,
    change: Option<Vec<f32>>,
}

/// Executes each action in a fresh scene of `o`.
/// An action the gripper cannot start (inside the object), that is not a
/// valid action at all, or whose simulation diverged counts as a failure.
fn execute_all(o: &Observed, actions: &[[f32; 10]], sim: &SimConfig) -> Result<Vec<Executed>> {
    actions
        .par_iter()
        .map(|v| {
            let mut scene = Scene::new(&o.model, o.state, sim)?;
            match execute(&mut scene, &Action::from_vector(v)) {
                Ok(outcome) => Ok(Executed {
                    mode: achieved_mode(&outcome.fractions_before, &outcome.fractions_after),
                    change: Some(
                        outcome
                            .fractions_after
                            .iter()
                            .zip(&outcome.fractions_before)
                            .map(|(a, b)| a - b)
                            .collect(),
                    ),
                }),
                Err(actaim_sim::Error::InvalidAction(
                    ActionError::StartInsideObject(_)
                    | ActionError::NotFinite(_)
                    | ActionError::NonUnitQuaternion(_)
                    | ActionError::NonUnitDirection(_),
                ))
                | Err(actaim_sim::Error::Diverged { .. }) => Ok(Executed::default()),
                Err(e) => Err(Error::from(e)),
            }
        })
        .collect()
}

/// The modes of executed proposals, padded with failures to `n`.
fn modes_of(executed: &[Executed], n: usize) -> Vec<Option<Mode>> {
    pad_failures(executed.iter().map(|e| e.mode).collect(), n)
}

/// How each proposal moved the DoFs, seen from the goal `mode`.
fn motions_of(executed: &[Executed], mode: Mode, n: usize) -> Vec<Option<GoalMotion>> {
    let mut out: Vec<Option<GoalMotion>> = executed
        .iter()
        .map(|e| {
            let change = e.change.as_ref()?;
            let goal = change.get(mode.dof).copied().unwrap_or(0.0);
            let toward = match mode.direction {
                Direction::Increase => goal,
                Direction::Decrease => -goal,
            };
            let other = change
                .iter()
                .enumerate()
                .filter(|(d, _)| *d != mode.dof)
                .map(|(_, c)| c.abs())
                .fold(0.0, f32::max);
            Some(GoalMotion { toward, other })
        })
        .collect();
    out.resize(n.max(out.len()), None);
    out
}

fn random_proposals(o: &Observed, n: usize, rng: &mut ChaCha8Rng) -> Vec<[f32; 10]> {
    let eye = o.observation.camera.eye_world();
    (0..n)
        .filter_map(|_| {
            actaim_sim::random_policy::random_action(&o.observation.cloud.points_world, eye, rng)
                .map(|a| a.to_vector())
        })
        .collect()
}

/// The Where2Act-style baseline's proposals: `n` split evenly over its
/// primitives (push first), or all of one primitive.
fn primitive_proposals(
    model: &LoadedModel,
    prepared: &actaim_trainer::propose::Prepared,
    primitives: &[(Primitive, usize)],
    settings: &ProposalSettings,
    rng: &mut ChaCha8Rng,
) -> Vec<[f32; 10]> {
    let device = model.device();
    let mut out = Vec::new();
    for &(p, n) in primitives {
        if n > 0 {
            out.extend(model.propose(prepared, &p.code(n as i64, device), settings, rng));
        }
    }
    out
}

fn pad_failures(mut outcomes: Vec<Option<Mode>>, n: usize) -> Vec<Option<Mode>> {
    // No visible point: nothing proposed; each missing proposal failed.
    outcomes.resize(n.max(outcomes.len()), None);
    outcomes
}

/// Runs the whole evaluation.
///
/// # Errors
/// If an object cannot be built or simulated, or a model fails.
pub fn evaluate(models: &Models, config: &EvalConfig) -> Result<EvalResults> {
    let mut keys: Vec<ObservationKey> = Vec::new();
    for &split in &TEST_SPLITS {
        keys.extend(test_observations(split, &config.selection)?);
    }
    evaluate_on(models, config, &keys)
}

/// Runs the evaluation on `keys` (the validation split's observations, in
/// `actaim tune`; the test splits' in [`evaluate`]).
///
/// # Errors
/// As [`evaluate`]; bad proposal settings too.
pub fn evaluate_on(
    models: &Models,
    config: &EvalConfig,
    keys: &[ObservationKey],
) -> Result<EvalResults> {
    if config.proposals == 0 {
        return Err(Error::Config("proposals must be at least 1".into()));
    }
    config.proposal.check().map_err(Error::Config)?;
    config
        .goal_proposal
        .check()
        .map_err(|e| Error::Config(format!("goal: {e}")))?;
    config
        .where2act_proposal
        .check()
        .map_err(|e| Error::Config(format!("where2act: {e}")))?;
    let region = config.goal_region_m;
    if !(region.is_finite() && region >= 0.0) {
        return Err(Error::Config(format!(
            "goal region {region}: must be a finite number of metres >= 0 (0: off)"
        )));
    }
    let heat_every = keys
        .len()
        .checked_div(config.heatmaps)
        .map_or(usize::MAX, |k| k.max(1));
    let bar = ProgressBar::new(keys.len() as u64).with_style(
        ProgressStyle::with_template(
            "eval [{bar:30}] {pos}/{len} observations {elapsed_precise} (eta {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut results = EvalResults::default();
    let mut running: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    let mut timings = Timings::default();
    for (i, key) in keys.iter().enumerate() {
        let o = Timings::time(&mut timings.observe, || observe_key(key, config))?;
        let heat = i % heat_every == 0 && results.point_scores.len() < config.heatmaps;
        let (t1, t2, scores) = evaluate_one(models, config, key, &o, heat, &mut timings)?;
        for r in &t1 {
            let e = running.entry(r.method.clone()).or_default();
            e.0 += r.outcomes.iter().filter(|m| m.is_some()).count();
            e.1 += r.outcomes.len();
        }
        results.table1.extend(t1);
        results.table2.extend(t2);
        results.point_scores.extend(scores);
        bar.inc(1);
        bar.set_message(
            running
                .iter()
                .map(|(m, (s, n))| format!("{m} {:.0}%", 100.0 * *s as f64 / (*n).max(1) as f64))
                .collect::<Vec<_>>()
                .join(" "),
        );
    }
    bar.finish_and_clear();
    let simulate = timings.simulate.as_secs_f64();
    tracing::info!(
        observations = keys.len(),
        episodes = timings.episodes,
        observe_s = timings.observe.as_secs_f64(),
        propose_s = timings.propose.as_secs_f64(),
        simulate_s = simulate,
        episodes_per_s = timings.episodes as f64 / simulate.max(1e-9),
        "evaluation done"
    );
    Ok(results)
}

type OneResult = (
    Vec<ObservationOutcomes>,
    Vec<GoalOutcomes>,
    Option<PointScores>,
);

fn evaluate_one(
    models: &Models,
    config: &EvalConfig,
    key: &ObservationKey,
    o: &Observed,
    heat: bool,
    timings: &mut Timings,
) -> Result<OneResult> {
    let n = config.proposals;
    let settings = config.proposal;
    let start = std::time::Instant::now();
    // Table I: every method's proposals, then all simulated together.
    let mut proposals: Vec<(&str, Vec<[f32; 10]>)> = Vec::new();
    if !models.without_random {
        proposals.push((
            "random",
            random_proposals(o, n, &mut rng_for(config.seed, key, "random")),
        ));
    }
    let mut point_scores = None;
    for (name, model) in [
        ("actaim", &models.actaim),
        ("actaim_triplane", &models.actaim_triplane),
    ] {
        let Some(model) = model else { continue };
        let task = task_data(key, o, &model.encoder.description().input)?;
        let prepared = model.prepare(task);
        let mut rng = rng_for(config.seed, key, name);
        let (z, proposed) = model.propose_from_prior(&prepared, n, &settings, &mut rng);
        proposals.push((name, proposed));
        if heat && name == "actaim" && !prepared.is_empty() {
            point_scores = Some(heatmap(key, o, model, &prepared, &z));
        }
    }
    // Prepared once per observation: Table I and both goals use it.
    let where2act = match &models.where2act {
        Some(model) => Some((
            model,
            model.prepare(task_data(key, o, &model.encoder.description().input)?),
        )),
        None => None,
    };
    if let Some((model, prepared)) = &where2act {
        let split = [(Primitive::Push, n / 2), (Primitive::Pull, n - n / 2)];
        let mut rng = rng_for(config.seed, key, "where2act");
        proposals.push((
            "where2act",
            primitive_proposals(
                model,
                prepared,
                &split,
                &config.where2act_proposal,
                &mut rng,
            ),
        ));
    }
    timings.propose += start.elapsed();
    let mut table1 = Vec::new();
    for (method, actions) in &proposals {
        let executed = Timings::time(&mut timings.simulate, || {
            execute_all(o, actions, &config.sim)
        })?;
        timings.episodes += executed.len();
        table1.push(ObservationOutcomes {
            method: (*method).to_string(),
            key: key.clone(),
            gt_modes: o.gt_modes.clone(),
            object_modes: all_modes(o.fractions.len()),
            outcomes: modes_of(&executed, n),
        });
    }
    let table2 = goals(models, where2act.as_ref(), config, key, o, timings)?;
    Ok((table1, table2, point_scores))
}

fn heatmap(
    key: &ObservationKey,
    o: &Observed,
    model: &LoadedModel,
    prepared: &actaim_trainer::propose::Prepared,
    z: &Tensor,
) -> PointScores {
    let scores = model.point_scores(prepared, &z.narrow(0, 0, 1));
    let scores: Vec<f32> = Vec::<f32>::try_from(scores.view([-1])).unwrap_or_default();
    let mut out = PointScores {
        name: format!(
            "{} s{} v{} ({})",
            key.object, key.state, key.view, key.split
        ),
        ..PointScores::default()
    };
    for (p, s) in prepared.cloud.iter().zip(scores) {
        if let Some((u, v, _)) = o.observation.camera.project(glam::Vec3::from_array(*p)) {
            out.points_2d.push((f64::from(u), f64::from(v)));
            out.scores.push(f64::from(s));
        }
    }
    out
}

/// The goal of `task` from `o`: a feasible mode of that direction (drawn
/// with `rng` when there are several) and the DoF fractions that reach it.
fn goal_for(
    task: GoalTask,
    o: &Observed,
    step: f32,
    rng: &mut ChaCha8Rng,
) -> Option<(Mode, Vec<f32>)> {
    let direction = match task {
        GoalTask::DecDof => Direction::Decrease,
        GoalTask::IncDof => Direction::Increase,
    };
    let candidates: Vec<Mode> = o
        .gt_modes
        .iter()
        .copied()
        .filter(|m| m.direction == direction)
        .collect();
    if candidates.is_empty() {
        return None;
    }
    let mode = candidates[rng.random_range(0..candidates.len())];
    let mut fractions = o.fractions.clone();
    let f = &mut fractions[mode.dof];
    *f = match direction {
        Direction::Increase => (*f + step).min(1.0),
        Direction::Decrease => (*f - step).max(0.0),
    };
    Some((mode, fractions))
}

fn goals(
    models: &Models,
    where2act: Option<&(&LoadedModel, actaim_trainer::propose::Prepared)>,
    config: &EvalConfig,
    key: &ObservationKey,
    o: &Observed,
    timings: &mut Timings,
) -> Result<Vec<GoalOutcomes>> {
    let n = config.goal_proposals;
    if n == 0 || (models.goal.is_none() && where2act.is_none()) {
        return Ok(Vec::new());
    }
    let start = std::time::Instant::now();
    let goal_model = match &models.goal {
        Some(model) => {
            let input = model.encoder.description().input;
            Some((model, input, model.prepare(task_data(key, o, &input)?)))
        }
        None => None,
    };
    timings.propose += start.elapsed();
    let mut out = Vec::new();
    for task in GoalTask::ALL {
        let mut rng = rng_for(config.seed, key, task.name());
        let Some((mode, fractions)) = goal_for(task, o, config.goal_step, &mut rng) else {
            continue;
        };
        let goal_change = (fractions[mode.dof] - o.fractions[mode.dof]).abs();
        let start = std::time::Instant::now();
        let mut proposals: Vec<(&str, Vec<[f32; 10]>)> = Vec::new();
        let goal_scene = Scene::with_fractions(&o.model, &fractions, &config.sim)?;
        let (camera, goal_image) =
            render_view(&goal_scene, &o.framing, o.view, &config.observe, false)?;
        // The candidate points of a method's goal proposals: those whose
        // surface the goal image shows moved, where the goal region is on.
        let in_region = |prepared: &actaim_trainer::propose::Prepared| {
            let m = config.goal_region_m;
            (m > 0.0)
                .then(|| changed_points(&prepared.cloud, &camera, &goal_image, m))
                .filter(|keep| keep.len() >= MIN_REGION_POINTS)
                .map(|keep| prepared.subset(&keep))
        };
        if let Some((model, input, prepared)) = &goal_model {
            let goal_depth = preprocess(&goal_image, input)
                .map_err(|e| Error::Config(format!("goal image: {e}")))?;
            if let Some(z) = model.goal_latent(prepared, &goal_depth) {
                let z = z.repeat([n as i64, 1]);
                let settings = &config.goal_proposal;
                let region = in_region(prepared);
                let points = region.as_ref().unwrap_or(prepared);
                let actions = if config.goal_cue {
                    model.propose_toward(points, &z, &goal_depth, settings, &mut rng)
                } else {
                    model.propose(points, &z, settings, &mut rng)
                };
                proposals.push(("actaim", actions));
            }
        }
        if let Some((model, prepared)) = where2act {
            // Its own generator: its draws must not depend on whether a
            // goal model drew before it (and how many numbers it drew), or
            // its column would move with another method's settings. (The
            // goal model keeps the task's generator, which drew the goal.)
            let mut rng = rng_for(config.seed, key, &format!("{}/where2act", task.name()));
            // Where2Act knows its primitives' motions: push for a goal
            // that closes, pull for one that opens.
            let primitive = match task {
                GoalTask::DecDof => Primitive::Push,
                GoalTask::IncDof => Primitive::Pull,
            };
            let region = if config.where2act_goal_region {
                in_region(prepared)
            } else {
                None
            };
            proposals.push((
                "where2act",
                primitive_proposals(
                    model,
                    region.as_ref().unwrap_or(prepared),
                    &[(primitive, n)],
                    &config.where2act_proposal,
                    &mut rng,
                ),
            ));
        }
        timings.propose += start.elapsed();
        for (method, actions) in proposals {
            let executed = Timings::time(&mut timings.simulate, || {
                execute_all(o, &actions, &config.sim)
            })?;
            timings.episodes += executed.len();
            out.push(GoalOutcomes {
                method: method.to_string(),
                task,
                key: key.clone(),
                goal: mode,
                goal_change,
                reached: modes_of(&executed, n)
                    .iter()
                    .map(|m| *m == Some(mode))
                    .collect(),
                motions: motions_of(&executed, mode, n),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// The current observation of storage_furniture_0 (three drawers) and,
    /// per drawer, the points the goal region keeps when only that drawer
    /// moves 30 % of its range.
    fn regions() -> (usize, Vec<usize>, Vec<Vec<usize>>) {
        let config = EvalConfig::default();
        let key = ObservationKey {
            split: actaim_objects::Split::UnseenStates,
            category: actaim_objects::CategoryName::new("storage_furniture"),
            object: "storage_furniture_0".into(),
            instance: 0,
            state: 1,
            view: 2,
        };
        let o = observe_key(&key, &config).unwrap();
        let cloud: Vec<[f32; 3]> = o
            .observation
            .cloud
            .points_world
            .iter()
            .map(|p| p.to_array())
            .collect();
        let region_for = |fractions: &[f32]| {
            let scene = Scene::with_fractions(&o.model, fractions, &config.sim).unwrap();
            let (camera, image) =
                render_view(&scene, &o.framing, o.view, &config.observe, false).unwrap();
            changed_points(&cloud, &camera, &image, GOAL_REGION_M)
        };
        let unchanged = region_for(&o.fractions);
        let moved = (0..o.fractions.len())
            .map(|d| {
                let mut f = o.fractions.clone();
                f[d] = if f[d] < 0.5 { f[d] + 0.3 } else { f[d] - 0.3 };
                region_for(&f)
            })
            .collect();
        (cloud.len(), unchanged, moved)
    }

    #[test]
    fn the_goal_region_is_the_part_that_moves_and_only_it() {
        let (points, unchanged, moved) = regions();
        assert!(points > 100, "{points} visible points");
        assert!(
            unchanged.is_empty(),
            "{} points changed with no goal",
            unchanged.len()
        );
        assert_eq!(moved.len(), 3);
        for (d, r) in moved.iter().enumerate() {
            assert!(
                r.len() >= MIN_REGION_POINTS,
                "drawer {d}: {} points",
                r.len()
            );
            assert!(r.len() < points / 2, "drawer {d}: {} of {points}", r.len());
        }
        // Each drawer's region is its own: two drawers share few points.
        for a in 0..3 {
            for b in a + 1..3 {
                let shared = moved[a].iter().filter(|i| moved[b].contains(i)).count();
                let smaller = moved[a].len().min(moved[b].len());
                assert!(
                    shared * 5 < smaller,
                    "drawers {a} and {b} share {shared} of {smaller}"
                );
            }
        }
    }
}
