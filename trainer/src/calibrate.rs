//! The label threshold's unit, measured on a freshly trained encoder: the
//! median code change of the training interactions that changed the depth
//! image (see `actaim_encoder::threshold`). Written into the encoder's
//! description, so that every worker that loads the encoder thresholds in
//! the same unit.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::Path;

use actaim_encoder::threshold::{change_unit, image_changed};
use actaim_encoder::{DepthEncoder, embedding_change};
use actaim_store::ShardSet;

use crate::error::{Error, Result, io};

/// Measures the change unit of the encoder bundle at `bundle` on every
/// interaction of `shards`, writes it into the bundle and returns it
/// (`None`: no interaction changed the image; the bundle keeps no unit).
///
/// # Errors
/// An unreadable bundle or shard, or an image the encoder does not take.
pub fn calibrate_bundle(bundle: &Path, shards: &ShardSet) -> Result<Option<f32>> {
    let bytes = std::fs::read(bundle).map_err(io(bundle))?;
    let encoder = DepthEncoder::from_bytes(&bytes)?;
    let mut before: HashMap<String, Vec<f32>> = HashMap::new();
    let (mut changes, mut interactions) = (Vec::new(), 0u64);
    for entry in shards.entries() {
        let bad = |e: &dyn std::fmt::Display| Error::Data(format!("{}: {e}", entry.url));
        let reader = shards.open(entry).map_err(|e| bad(&e))?;
        for record in reader.interactions() {
            let r = record.map_err(|e| bad(&e))?;
            interactions += 1;
            if !image_changed(&r.task.depth_before, &r.interaction.depth_after) {
                continue;
            }
            let code0 = match before.entry(r.interaction.task_id.clone()) {
                Entry::Occupied(e) => e.into_mut(),
                Entry::Vacant(e) => e.insert(encoder.encode(&r.task.depth_before)?),
            };
            let code1 = encoder.encode(&r.interaction.depth_after)?;
            changes.push(embedding_change(code0, &code1));
        }
    }
    let changed = changes.len();
    let unit = change_unit(changes);
    tracing::info!(
        interactions,
        changed,
        unit = unit.unwrap_or(f32::NAN),
        "the encoder's change unit"
    );
    let calibrated = encoder.with_change_unit(unit)?;
    std::fs::write(bundle, calibrated.to_bytes()?).map_err(io(bundle))?;
    Ok(unit)
}
