//! The label threshold, in a unit measured on the encoder itself.
//!
//! A label is `||E(D1) - E(D0)|| >= threshold`. In raw code distance, the
//! public code's `0.1 / DoF` means a different thing for every trained
//! autoencoder: two autoencoders trained on the same kind of data, from two
//! seeds, can scale their codes' changes differently (in this project's
//! seeds 0 and 1, the same threshold labeled 9,221 and 2,307 successes).
//! So the trainer measures each encoder's *change unit* on its own training
//! interactions ([`change_unit`] of the changes that [`image_changed`]
//! admits), writes it into the encoder's
//! description, and workers threshold at `lambda / DoF x unit`.

use actaim_camera::DepthImage;

/// `lambda` per DoF for an encoder without a change unit: raw code distance,
/// the public code's `0.1 / DoF`.
pub const RAW_LAMBDA: f32 = 0.1;

/// `lambda` per DoF in change units, for a calibrated encoder: chosen
/// from 0.2 to 1.0 as the one whose round-0 labels agree best with the
/// ground truth (mean F1 over the main job's seeds 0 and 1, training
/// objects only; 0.35 to 0.5 are within 0.003 of it). About the public
/// code's 0.1 / DoF in raw code distance, since a change unit is about 0.3.
pub const DEFAULT_RELATIVE_LAMBDA: f32 = 0.45;

/// A depth change larger than this (metres) at any pixel means the
/// interaction changed the image: only such pairs define the unit.
pub const CHANGED_PIXEL_M: f32 = 0.005;

/// The threshold of an object with `dof` DoFs for an encoder whose change
/// unit is `unit`: `absolute` when given (a campaign's explicit `lambda`),
/// else `relative / DoF x unit` (`relative` defaults to
/// [`DEFAULT_RELATIVE_LAMBDA`]), or [`RAW_LAMBDA`]` / DoF` for an encoder
/// without a unit.
#[must_use]
pub fn label_threshold(
    absolute: Option<f32>,
    relative: Option<f32>,
    dof: usize,
    unit: Option<f32>,
) -> f32 {
    let per_dof = |lambda: f32| lambda / dof.max(1) as f32;
    match (absolute, unit) {
        (Some(l), _) => l,
        (None, Some(u)) => per_dof(relative.unwrap_or(DEFAULT_RELATIVE_LAMBDA)) * u,
        (None, None) => per_dof(RAW_LAMBDA),
    }
}

/// The change unit: the median of `changes`, the `||E(after) -
/// E(before)||` of interactions whose depth image changed (see
/// [`image_changed`]; one that left the image as it was is no evidence of
/// the code's scale). `None` without any positive change.
#[must_use]
pub fn change_unit(mut changes: Vec<f32>) -> Option<f32> {
    changes.retain(|c| c.is_finite() && *c > 0.0);
    if changes.is_empty() {
        return None;
    }
    changes.sort_by(f32::total_cmp);
    Some(changes[changes.len() / 2])
}

/// Whether any pixel's depth differs by more than [`CHANGED_PIXEL_M`].
#[must_use]
pub fn image_changed(before: &DepthImage, after: &DepthImage) -> bool {
    before.depth_m.len() != after.depth_m.len()
        || before
            .depth_m
            .iter()
            .zip(&after.depth_m)
            .any(|(a, b)| (a - b).abs() > CHANGED_PIXEL_M)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_explicit_lambda_wins_then_the_unit_scales_the_relative_one() {
        assert_eq!(label_threshold(Some(0.3), Some(2.0), 2, Some(0.5)), 0.3);
        assert_eq!(label_threshold(None, Some(2.0), 2, Some(0.5)), 0.5);
        assert_eq!(
            label_threshold(None, None, 4, Some(0.5)),
            DEFAULT_RELATIVE_LAMBDA / 4.0 * 0.5
        );
        assert_eq!(label_threshold(None, Some(2.0), 2, None), RAW_LAMBDA / 2.0);
    }

    #[test]
    fn the_unit_is_the_median_of_the_positive_changes() {
        assert_eq!(change_unit(vec![0.0, 3.0, 1.0, 2.0, f32::NAN]), Some(2.0));
        assert_eq!(change_unit(vec![0.0, 0.0]), None);
    }

    #[test]
    fn an_image_changed_only_beyond_the_pixel_tolerance() {
        let mut a = DepthImage::empty(2, 2);
        a.depth_m = vec![1.0; 4];
        let mut b = a.clone();
        b.depth_m[3] = 1.0 + CHANGED_PIXEL_M / 2.0;
        assert!(!image_changed(&a, &b));
        b.depth_m[3] = 1.0 + 2.0 * CHANGED_PIXEL_M;
        assert!(image_changed(&a, &b));
    }
}
