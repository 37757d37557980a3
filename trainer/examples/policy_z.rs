//! DIAGNOSTIC: do the heads follow the mode latent z?
//!
//! On the labeled successes of the validation split (or the training
//! split), at each success's own point:
//! - the cosine between the policy's F and the F that succeeded, with z the
//!   posterior's mean of the interaction itself, of an opposite-mode
//!   partner (another success of the same observation whose embedding
//!   change points the other way, as for the goal fine-tuning's
//!   negatives), and 0 (the prior's centre);
//! - Q's probability of the action that succeeded under its own z, with F
//!   reversed, and under the partner's z;
//! - how far apart the two latents are.
//!
//! If the heads follow z, the partner's z turns the policy's F away from
//! the one that succeeded and lowers Q. Reads no ground truth.
//!
//! ```sh
//! cargo run --release -p actaim-trainer --example policy_z -- \
//!     runs/seed-0/actaim/actaim.safetensors runs/seed-0/shards [validation|train]
//! ```

use std::path::PathBuf;

use actaim_trainer::data::{Dataset, Labels, Split};
use actaim_trainer::model::Inputs;
use actaim_trainer::train::{codes, load_model};
use tch::{Kind, Tensor};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Rowwise dot products of `[N, D]` tensors.
fn dot(a: &Tensor, b: &Tensor) -> Result<Vec<f32>> {
    Ok(Vec::try_from((a * b).sum_dim_intlist(
        [1i64].as_slice(),
        false,
        Kind::Float,
    ))?)
}

fn norms(a: &Tensor) -> Result<Vec<f32>> {
    Ok(Vec::try_from(a.norm_scalaropt_dim(
        2,
        [1i64].as_slice(),
        false,
    ))?)
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

fn share_below_zero(v: &[f32]) -> f32 {
    100.0 * v.iter().filter(|x| **x < 0.0).count() as f32 / v.len().max(1) as f32
}

#[derive(Default)]
struct Tally {
    own: Vec<f32>,
    partner: Vec<f32>,
    zero: Vec<f32>,
    q_own: Vec<f32>,
    q_reversed: Vec<f32>,
    q_partner: Vec<f32>,
    z_norm: Vec<f32>,
    z_cos: Vec<f32>,
    z_dist: Vec<f32>,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("policy_z: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(ck), Some(shards)) = (args.first(), args.get(1)) else {
        return Err("usage: policy_z CHECKPOINT SHARDS [validation|train]".into());
    };
    let split = match args.get(2).map(String::as_str) {
        None | Some("validation") => Split::Validation,
        Some("train") => Split::Train,
        Some(other) => return Err(format!("unknown split '{other}'").into()),
    };
    let loaded = load_model(&PathBuf::from(ck), Default::default())?;
    let m = &loaded.model;
    let dataset = Dataset::open_folder(
        &PathBuf::from(shards),
        loaded.meta.encoder.input,
        loaded.meta.options.loader(),
    )?;
    let mut t = Tally::default();
    tch::no_grad(|| -> Result<()> {
        for batch in dataset.batches(0, split, Labels::LabeledOnly) {
            let inputs = Inputs::of_batch(&batch, loaded.vs.device());
            let (e0, e1) = codes(&loaded.encoder, &inputs);
            let (mu, _, _) = m.modes.encode(&e0, &e1, false);
            let a = &inputs.actions;
            let (quat, point, f) = (a.narrow(1, 0, 4), a.narrow(1, 4, 3), a.narrow(1, 7, 3));
            let f = &f / (f.norm_scalaropt_dim(2, [1i64].as_slice(), true) + 1e-8);
            let vp = m.point_features(&inputs, &inputs.task_index, &point);
            let success: Vec<bool> = Vec::<f32>::try_from(&inputs.labels)?
                .iter()
                .map(|y| *y > 0.5)
                .collect();
            let keep = |v: Vec<f32>| -> Vec<f32> {
                v.into_iter()
                    .zip(&success)
                    .filter(|(_, s)| **s)
                    .map(|(x, _)| x)
                    .collect()
            };
            t.own.extend(keep(dot(&m.policy(&vp, &mu, &point).1, &f)?));
            t.zero
                .extend(keep(dot(&m.policy(&vp, &mu.zeros_like(), &point).1, &f)?));
            t.q_own.extend(keep(Vec::try_from(
                m.q_logit(&vp, &mu, &quat, &f).sigmoid(),
            )?));
            t.q_reversed.extend(keep(Vec::try_from(
                m.q_logit(&vp, &mu, &quat, &(-&f)).sigmoid(),
            )?));
            t.z_norm.extend(keep(norms(&mu)?));
            // The negatives' rows: success `rows[k]`, its partner's image.
            let (aug, _, goal_codes) = actaim_trainer::goal::with_negatives(&inputs, &e0, &e1);
            let n = success.len();
            let extra = aug.labels.size()[0] - n as i64;
            if extra <= 0 {
                continue;
            }
            let all: Vec<Vec<f32>> = Vec::try_from(a)?;
            let appended: Vec<Vec<f32>> = Vec::try_from(aug.actions.narrow(0, n as i64, extra))?;
            let rows: Vec<i64> = appended
                .iter()
                .filter_map(|r| all.iter().position(|x| x == r).map(|i| i as i64))
                .collect();
            if rows.len() != appended.len() {
                return Err("a negative's action is not in its batch".into());
            }
            let rows = Tensor::from_slice(&rows).to_device(mu.device());
            let (mu_p, _, _) = m.modes.encode(
                &e0.index_select(0, &rows),
                &goal_codes.narrow(0, n as i64, extra),
                false,
            );
            let (vp_r, p_r, f_r) = (
                vp.index_select(0, &rows),
                point.index_select(0, &rows),
                f.index_select(0, &rows),
            );
            let mu_r = mu.index_select(0, &rows);
            t.partner
                .extend(dot(&m.policy(&vp_r, &mu_p, &p_r).1, &f_r)?);
            t.q_partner.extend(Vec::<f32>::try_from(
                m.q_logit(&vp_r, &mu_p, &quat.index_select(0, &rows), &f_r)
                    .sigmoid(),
            )?);
            let cos = dot(&mu_r, &mu_p)?
                .iter()
                .zip(norms(&mu_r)?.iter().zip(norms(&mu_p)?))
                .map(|(d, (a, b))| d / (a * b + 1e-8))
                .collect::<Vec<f32>>();
            t.z_cos.extend(cos);
            t.z_dist.extend(norms(&(&mu_r - &mu_p))?);
        }
        Ok(())
    })?;
    println!(
        "successes {} (with an opposite-mode partner {})",
        t.own.len(),
        t.partner.len()
    );
    for (name, c) in [
        ("own z", &t.own),
        ("partner's z", &t.partner),
        ("z = 0", &t.zero),
    ] {
        println!(
            "policy F . successful F, {name}: mean {:.3}, below 0 on {:.1} %",
            mean(c),
            share_below_zero(c)
        );
    }
    println!(
        "Q of the successful action: own z {:.3}, F reversed {:.3}, partner's z {:.3}",
        mean(&t.q_own),
        mean(&t.q_reversed),
        mean(&t.q_partner)
    );
    println!(
        "latents: |z| {:.3}; a success's and its partner's: cosine {:.3}, distance {:.3}",
        mean(&t.z_norm),
        mean(&t.z_cos),
        mean(&t.z_dist)
    );
    Ok(())
}
