//! The dataset over committed shards (of a folder, an S3 store, or a
//! coordinator's list): streaming reads in a seeded shard order, fetching
//! and decoding on worker threads ahead of training, a shuffle buffer, and
//! batches of
//! (task observation, depth after, action, label) with a task-level
//! train/validation split.
//!
//! Deterministic: shards are decoded in parallel but handed on in a fixed
//! order, and the shuffle buffer draws from a seeded rng, so the same seed
//! gives the same batches on any number of threads.
//!
//! Only the self-supervised fields are read: ground truth lives on its own
//! channel and the reader used here never decodes it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, sync_channel};

use actaim_camera::Camera;
use actaim_encoder::{InputSpec, preprocess};
use actaim_shards::{ShardReader, TaskObservation};
use actaim_store::{S3Options, ShardEntry, ShardSet};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::{Error, Result};

/// The shards a dataset reads, shared with its decoding threads.
pub type Shards = Arc<ShardSet>;

/// One task's observation, prepared once and shared by its samples.
#[derive(Debug)]
pub struct TaskData {
    /// `category_instance/sN/vM`.
    pub task_id: String,
    /// The TSDF, `resolution^3` values in `[-1, 1]`, x-major as the camera
    /// crate stores it.
    pub tsdf: Vec<f32>,
    /// Voxels per side.
    pub resolution: usize,
    /// The grid's minimum corner (world, m).
    pub tsdf_origin: [f32; 3],
    /// Voxel side (m).
    pub voxel_m: f32,
    /// The object's visible points (world, m): candidate contact points.
    pub cloud: Vec<[f32; 3]>,
    /// The depth image before, normalised for the encoder (`H*W`).
    pub depth_before: Vec<f32>,
    /// The camera both depth images were rendered with: where a point lies
    /// in them (the goal cue, [`crate::goal_cue`]).
    pub camera: Camera,
}

/// One interaction.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Its task.
    pub task: Arc<TaskData>,
    /// The depth image after, normalised for the encoder (`H*W`).
    pub depth_after: Vec<f32>,
    /// `(quaternion xyzw, point, F)`, world frame.
    pub action: [f32; 10],
    /// The self-supervised label y (embedding change >= lambda).
    pub label: bool,
    /// False for bootstrap interactions, collected before any encoder.
    pub labeled: bool,
    /// The coordinator's id of the action (what exactly-once is about).
    pub action_id: u64,
}

/// A batch: samples grouped so that each task's observation appears once.
#[derive(Clone, Debug)]
pub struct Batch {
    /// The distinct tasks of the batch.
    pub tasks: Vec<Arc<TaskData>>,
    /// Per sample, its index in `tasks`.
    pub task_index: Vec<i64>,
    /// `B*H*W` normalised depth after.
    pub depth_after: Vec<f32>,
    /// Per sample.
    pub actions: Vec<[f32; 10]>,
    /// Per sample, 0 or 1.
    pub labels: Vec<f32>,
    /// Per sample, the coordinator's id of its action.
    pub action_ids: Vec<u64>,
}

impl Batch {
    /// Samples in the batch.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    fn from_samples(samples: Vec<Sample>) -> Self {
        let mut tasks: Vec<Arc<TaskData>> = Vec::new();
        let mut index: BTreeMap<String, i64> = BTreeMap::new();
        let mut batch = Batch {
            tasks: Vec::new(),
            task_index: Vec::with_capacity(samples.len()),
            depth_after: Vec::new(),
            actions: Vec::with_capacity(samples.len()),
            labels: Vec::with_capacity(samples.len()),
            action_ids: Vec::with_capacity(samples.len()),
        };
        for s in samples {
            let i = *index.entry(s.task.task_id.clone()).or_insert_with(|| {
                tasks.push(Arc::clone(&s.task));
                tasks.len() as i64 - 1
            });
            batch.task_index.push(i);
            batch.depth_after.extend_from_slice(&s.depth_after);
            batch.actions.push(s.action);
            batch.labels.push(if s.label { 1.0 } else { 0.0 });
            batch.action_ids.push(s.action_id);
        }
        batch.tasks = tasks;
        batch
    }
}

/// Which tasks a pass reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Tasks not held out.
    Train,
    /// The held-out tasks.
    Validation,
    /// Every task.
    All,
}

/// Which interactions a pass reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Labels {
    /// Every interaction (the autoencoder needs images only).
    Any,
    /// Only those labeled by an encoder (the ActAIM model).
    LabeledOnly,
    /// BASELINE ONLY (Where2Act-style): the interactions ActAIM trains on
    /// (those labeled by an encoder: the same samples, so equal epochs are
    /// equal budgets), each label replaced by the simulator's ground truth
    /// (a DoF moved >= 10 % of its range), read from the shards'
    /// evaluation channel. The paper gives Where2Act the modes; ActAIM
    /// never reads this.
    GroundTruthSuccess,
}

/// How batches are made.
#[derive(Clone, Debug)]
pub struct LoaderConfig {
    /// Samples per batch.
    pub batch_size: usize,
    /// Samples held in the shuffle buffer.
    pub shuffle_buffer: usize,
    /// Threads decoding shards.
    pub threads: usize,
    /// Every `validation_every`-th task (in sorted order) is held out; 0:
    /// none.
    pub validation_every: usize,
    /// Shard order and shuffling derive from it (and the epoch).
    pub seed: u64,
    /// Drop a last batch smaller than `batch_size`.
    pub drop_last: bool,
    /// Draw up to this many samples of one task together (1: independent
    /// draws): fewer distinct tasks per batch, fewer TSDFs to encode.
    pub samples_per_task: usize,
}

impl Default for LoaderConfig {
    fn default() -> Self {
        Self {
            batch_size: 64,
            shuffle_buffer: 2048,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            validation_every: 10,
            seed: 0,
            drop_last: false,
            samples_per_task: 1,
        }
    }
}

/// The committed shards of a folder, a store or a coordinator's list,
/// their tasks and the split.
#[derive(Clone, Debug)]
pub struct Dataset {
    set: Arc<ShardSet>,
    shards: Vec<ShardEntry>,
    validation_tasks: Arc<BTreeSet<String>>,
    tasks: Vec<String>,
    interactions: u64,
    input: InputSpec,
    config: LoaderConfig,
}

impl Dataset {
    /// The committed shards of the folder `dir` (see [`Dataset::open`]).
    ///
    /// # Errors
    /// As [`Dataset::open`].
    pub fn open_folder(dir: &Path, input: InputSpec, config: LoaderConfig) -> Result<Self> {
        let set = ShardSet::from_store(&dir.display().to_string(), &S3Options::default())
            .map_err(|e| Error::Data(format!("{}: {e}", dir.display())))?;
        Self::open(Arc::new(set), input, config)
    }

    /// Opens every shard of `set` once for its tasks (on the decoding
    /// threads). A shard that cannot be read (cut short, corrupt, or not
    /// the object that was committed) is skipped with a warning that names
    /// it.
    ///
    /// # Errors
    /// [`Error::Data`] if the set holds no readable shard.
    pub fn open(set: Arc<ShardSet>, input: InputSpec, config: LoaderConfig) -> Result<Self> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads.max(1))
            .build()
            .map_err(|e| Error::Data(format!("decoding threads: {e}")))?;
        let opened: Vec<_> = pool.install(|| {
            set.entries()
                .par_iter()
                .map(|entry| {
                    let r = set
                        .open(entry)
                        .map_err(|e| e.to_string())
                        .and_then(|r| Ok((r.tasks().map_err(|e| e.to_string())?, content_key(&r))));
                    (entry.clone(), r)
                })
                .collect()
        });
        let mut shards = Vec::new();
        let mut tasks = BTreeSet::new();
        let mut interactions = 0;
        for (entry, opened) in opened {
            match opened {
                Ok((summaries, key)) => {
                    interactions += summaries.iter().map(|t| t.interactions).sum::<u64>();
                    tasks.extend(summaries.into_iter().map(|t| t.task_id));
                    shards.push((key, entry));
                }
                Err(e) => tracing::warn!(
                    shard = %entry.url,
                    "skipping a shard that cannot be read: {e} (try `actaim shards recover`)"
                ),
            }
        }
        if shards.is_empty() {
            return Err(Error::Data(format!(
                "no readable committed shard in {}",
                set.source()
            )));
        }
        // File names say which worker wrote a shard, which depends on
        // scheduling; the first action's id does not: the same campaign
        // gives the same shard order, hence the same batches.
        shards.sort_by(|a, b| (a.0, &a.1.name).cmp(&(b.0, &b.1.name)));
        let shards: Vec<ShardEntry> = shards.into_iter().map(|(_, e)| e).collect();
        let tasks: Vec<String> = tasks.into_iter().collect();
        let validation_tasks = if config.validation_every == 0 || tasks.len() < 2 {
            BTreeSet::new()
        } else {
            tasks
                .iter()
                .enumerate()
                .filter(|(i, _)| i % config.validation_every == config.validation_every - 1)
                .map(|(_, t)| t.clone())
                .collect()
        };
        Ok(Self {
            set,
            shards,
            validation_tasks: Arc::new(validation_tasks),
            tasks,
            interactions,
            input,
            config,
        })
    }

    /// The shards read, in their content order.
    pub fn shards(&self) -> &[ShardEntry] {
        &self.shards
    }

    /// Every task id, sorted.
    pub fn tasks(&self) -> &[String] {
        &self.tasks
    }

    /// Interactions in the shards, by their indexes (all tasks, labeled or
    /// not).
    pub fn interactions(&self) -> u64 {
        self.interactions
    }

    /// The held-out task ids.
    pub fn validation_tasks(&self) -> &BTreeSet<String> {
        &self.validation_tasks
    }

    /// The loader's configuration.
    pub fn config(&self) -> &LoaderConfig {
        &self.config
    }

    /// The batches of one pass. Decoding runs ahead on a background thread
    /// while the caller trains.
    pub fn batches(&self, epoch: u64, split: Split, labels: Labels) -> Batches {
        let mut order = self.shards.clone();
        let seed = self.config.seed ^ epoch.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let chunk = self.config.threads.max(1);
        let (tx, rx) = sync_channel::<Vec<Sample>>(2);
        let input = self.input;
        let validation = Arc::clone(&self.validation_tasks);
        let threads = self.config.threads.max(1);
        let set = Arc::clone(&self.set);
        std::thread::spawn(move || {
            let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                Ok(p) => p,
                Err(e) => {
                    tracing::error!("decoding threads: {e}");
                    return;
                }
            };
            for entries in order.chunks(chunk) {
                // Fetched and decoded in parallel, handed on in order:
                // deterministic.
                let decoded: Vec<Vec<Sample>> = pool.install(|| {
                    entries
                        .par_iter()
                        .map(|e| read_shard(&set, e, &input, split, labels, &validation))
                        .collect()
                });
                for samples in decoded {
                    if tx.send(samples).is_err() {
                        return;
                    }
                }
            }
        });
        Batches {
            rx,
            pending: Vec::new().into_iter(),
            buffer: Vec::with_capacity(self.config.shuffle_buffer),
            capacity: self.config.shuffle_buffer.max(1),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed),
            batch_size: self.config.batch_size.max(1),
            per_task: self.config.samples_per_task.max(1),
            drop_last: self.config.drop_last,
            source_done: false,
        }
    }

    /// Every sample of a pass, in memory (for small sets and tests).
    pub fn samples(&self, split: Split, labels: Labels) -> Vec<Sample> {
        self.shards
            .iter()
            .flat_map(|e| {
                read_shard(
                    &self.set,
                    e,
                    &self.input,
                    split,
                    labels,
                    &self.validation_tasks,
                )
            })
            .collect()
    }

    /// How often a pass yields each action id, over every sample of every
    /// split: what the exactly-once checks count.
    pub fn yielded_per_action(&self) -> BTreeMap<u64, Yielded> {
        let mut counts: BTreeMap<u64, Yielded> = BTreeMap::new();
        for s in self.samples(Split::All, Labels::Any) {
            let c = counts.entry(s.action_id).or_default();
            c.samples += 1;
            c.positives += u64::from(s.label && s.labeled);
            c.labeled += u64::from(s.labeled);
        }
        counts
    }
}

/// What a pass yielded of one action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Yielded {
    /// Samples (more than one: the action is in the data twice).
    pub samples: u64,
    /// Of them labeled successes.
    pub positives: u64,
    /// Of them labeled (not bootstrap).
    pub labeled: u64,
}

fn keep_task(task: &str, split: Split, validation: &BTreeSet<String>) -> bool {
    match split {
        Split::All => true,
        Split::Train => !validation.contains(task),
        Split::Validation => validation.contains(task),
    }
}

/// Decodes one shard. A record that fails to decode ends the shard with a
/// warning naming it; what came before is kept.
fn read_shard(
    set: &ShardSet,
    entry: &ShardEntry,
    input: &InputSpec,
    split: Split,
    labels: Labels,
    validation: &BTreeSet<String>,
) -> Vec<Sample> {
    let path = &entry.url;
    let reader = match set.open(entry) {
        Ok(r) => r,
        Err(e) => {
            tracing::warn!(shard = %path, "skipping an unreadable shard: {e}");
            return Vec::new();
        }
    };
    let truth = match labels {
        Labels::GroundTruthSuccess => Some(ground_truth_successes(&reader)),
        _ => None,
    };
    let mut tasks: BTreeMap<String, Arc<TaskData>> = BTreeMap::new();
    let mut out = Vec::new();
    for record in reader.interactions() {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!(
                    shard = %path,
                    kept = out.len(),
                    "shard is corrupt after {} interactions; skipping the rest: {e}",
                    out.len()
                );
                break;
            }
        };
        let i = &record.interaction;
        if !keep_task(&i.task_id, split, validation) {
            continue;
        }
        let labeled = i.encoder_version > 0;
        if labels != Labels::Any && !labeled {
            continue;
        }
        let task = match tasks.get(&i.task_id) {
            Some(t) => Arc::clone(t),
            None => match task_data(&i.task_id, &record.task, input) {
                Ok(t) => {
                    let t = Arc::new(t);
                    tasks.insert(i.task_id.clone(), Arc::clone(&t));
                    t
                }
                Err(e) => {
                    tracing::warn!(shard = %path, task = %i.task_id, "skipping a task: {e}");
                    continue;
                }
            },
        };
        let depth_after = match preprocess(&i.depth_after, input) {
            Ok(d) => d,
            Err(e) => {
                tracing::warn!(shard = %path, action = i.action_index, "skipping an interaction: {e}");
                continue;
            }
        };
        let label = match &truth {
            Some(t) => match t.get(&record.position.index_in_shard) {
                Some(&success) => success,
                None => continue,
            },
            None => i.label,
        };
        out.push(Sample {
            task,
            depth_after,
            action: i.action,
            label,
            labeled,
            action_id: i.action_index,
        });
    }
    out
}

/// A shard's order key independent of its file name: the coordinator's id
/// of its first action (`u64::MAX` if it holds none).
fn content_key(reader: &ShardReader) -> u64 {
    reader
        .interactions()
        .next()
        .and_then(|r| r.ok())
        .map_or(u64::MAX, |r| r.interaction.action_index)
}

/// BASELINE ONLY: each interaction's ground-truth success, by its index in
/// the shard (see [`Labels::GroundTruthSuccess`]).
fn ground_truth_successes(reader: &ShardReader) -> BTreeMap<u32, bool> {
    reader
        .ground_truth()
        .map_while(|r| r.ok())
        .map(|r| (r.position.index_in_shard, r.ground_truth.mode.is_some()))
        .collect()
}

impl TaskData {
    /// A task's prepared observation (the evaluation builds these from a
    /// fresh single-view observation, training from the shards').
    ///
    /// # Errors
    /// If the depth image does not fit the encoder's input.
    pub fn from_observation(
        task_id: &str,
        obs: &TaskObservation,
        input: &InputSpec,
    ) -> Result<Self> {
        task_data(task_id, obs, input)
    }
}

fn task_data(task_id: &str, obs: &TaskObservation, input: &InputSpec) -> Result<TaskData> {
    let depth_before =
        preprocess(&obs.depth_before, input).map_err(|e| Error::Data(e.to_string()))?;
    let camera = obs
        .camera
        .to_camera()
        .map_err(|e| Error::Data(format!("{task_id}: {e}")))?;
    let t = &obs.tsdf;
    Ok(TaskData {
        task_id: task_id.to_string(),
        tsdf: t.values.clone(),
        resolution: t.resolution,
        tsdf_origin: t.origin_world.to_array(),
        voxel_m: t.voxel_m,
        cloud: obs
            .cloud
            .points_world
            .iter()
            .map(|p| p.to_array())
            .collect(),
        depth_before,
        camera,
    })
}

/// The batches of one pass (an iterator).
pub struct Batches {
    rx: Receiver<Vec<Sample>>,
    pending: std::vec::IntoIter<Sample>,
    buffer: Vec<Sample>,
    capacity: usize,
    rng: ChaCha8Rng,
    batch_size: usize,
    per_task: usize,
    drop_last: bool,
    source_done: bool,
}

impl Batches {
    fn next_sample(&mut self) -> Option<Sample> {
        loop {
            if let Some(s) = self.pending.next() {
                return Some(s);
            }
            match self.rx.recv() {
                Ok(v) => self.pending = v.into_iter(),
                Err(_) => return None,
            }
        }
    }

    /// The next sample out of the shuffle buffer.
    fn draw(&mut self) -> Option<Sample> {
        while !self.source_done && self.buffer.len() < self.capacity {
            match self.next_sample() {
                Some(s) => self.buffer.push(s),
                None => self.source_done = true,
            }
        }
        if self.buffer.is_empty() {
            return None;
        }
        let i = self.rng.random_range(0..self.buffer.len());
        Some(self.buffer.swap_remove(i))
    }

    /// Up to `n` more samples of `task` out of the buffer (in buffer order:
    /// deterministic).
    fn same_task(&mut self, task: &str, n: usize, into: &mut Vec<Sample>) {
        let mut taken = 0;
        let mut i = 0;
        while taken < n && i < self.buffer.len() {
            if self.buffer[i].task.task_id == task {
                into.push(self.buffer.swap_remove(i));
                taken += 1;
            } else {
                i += 1;
            }
        }
    }
}

impl Iterator for Batches {
    type Item = Batch;

    fn next(&mut self) -> Option<Batch> {
        let mut samples = Vec::with_capacity(self.batch_size);
        while samples.len() < self.batch_size {
            match self.draw() {
                Some(s) => {
                    let room = (self.batch_size - samples.len() - 1).min(self.per_task - 1);
                    let task = s.task.task_id.clone();
                    samples.push(s);
                    if room > 0 {
                        self.same_task(&task, room, &mut samples);
                    }
                }
                None => break,
            }
        }
        if samples.is_empty() || (self.drop_last && samples.len() < self.batch_size) {
            return None;
        }
        Some(Batch::from_samples(samples))
    }
}
