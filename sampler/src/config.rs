//! The sampler's part of a campaign file, with the paper's and the public
//! code's defaults.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gmm::FitOptions;

/// How the number of mixture components K is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KSelection {
    /// The K in `1..=k_max` with the lowest Bayesian information criterion.
    Bic,
    /// Exactly this K (still capped by the number of distinct samples).
    Fixed(usize),
}

/// The adaptive schedule's knobs (TOML/JSON: every field optional).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplerConfig {
    /// M, the actions drawn per task per round. The public ActAIM code uses
    /// 200 per round x 8 rounds; 32 suits a 2-core machine.
    pub actions_per_round: usize,
    /// The share of random actions in every round after the first (the
    /// paper's epsilon; the public code uses 0.2).
    pub eps: f32,
    /// The most mixture components; `None` is the public code's
    /// `2 * dof + 1` (each DoF two directions, plus "nothing happened").
    pub k_max: Option<usize>,
    /// How K is chosen within `1..=k_max`.
    pub k_selection: KSelection,
    /// EM iterations at most, per fit.
    pub em_max_iters: usize,
    /// EM stops when the mean log-likelihood per sample gains less than this.
    pub em_tol: f64,
    /// Added to every covariance's diagonal: keeps it positive definite on
    /// few or identical samples (units: squared action units).
    pub reg_covar: f64,
    /// The campaign seed; rounds derive theirs from it, the task and round.
    pub seed: u64,
    /// Split the mixture draws equally across its components instead of by
    /// their weights, as the public ActAIM code does: a rare mode's cluster
    /// gets as many tries as a common one's, which is what raises the share
    /// of rare modes over the random policy.
    pub equal_split: bool,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            actions_per_round: 32,
            eps: 0.2,
            k_max: None,
            k_selection: KSelection::Bic,
            em_max_iters: 100,
            em_tol: 1e-4,
            reg_covar: 1e-4,
            seed: 0,
            equal_split: true,
        }
    }
}

/// A guard against typos such as `actions_per_round = 2000000`: a round this
/// big would be one lease-able batch of many megabytes.
pub const MAX_ACTIONS_PER_ROUND: usize = 100_000;

impl SamplerConfig {
    /// Checks every field; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if !(1..=MAX_ACTIONS_PER_ROUND).contains(&self.actions_per_round) {
            return bad(
                "actions_per_round",
                format!(
                    "is {}, must be in 1..={MAX_ACTIONS_PER_ROUND}",
                    self.actions_per_round
                ),
            );
        }
        if !(0.0..=1.0).contains(&self.eps) {
            return bad("eps", format!("is {}, must be in [0, 1]", self.eps));
        }
        if self.k_max == Some(0) {
            return bad(
                "k_max",
                "is 0, must be at least 1 (or absent for 2*dof+1)".into(),
            );
        }
        if self.k_selection == KSelection::Fixed(0) {
            return bad("k_selection", "is fixed = 0, must be at least 1".into());
        }
        if self.em_max_iters == 0 {
            return bad("em_max_iters", "is 0, must be at least 1".into());
        }
        if !(self.em_tol.is_finite() && self.em_tol > 0.0) {
            return bad(
                "em_tol",
                format!("is {}, must be finite and > 0", self.em_tol),
            );
        }
        if !(self.reg_covar.is_finite() && self.reg_covar > 0.0) {
            return bad(
                "reg_covar",
                format!("is {}, must be finite and > 0", self.reg_covar),
            );
        }
        Ok(())
    }

    /// The largest K for an object with `dof` degrees of freedom.
    pub fn k_max_for(&self, dof: usize) -> usize {
        self.k_max.unwrap_or(2 * dof + 1).max(1)
    }

    /// The fit settings for one task's mixture; `seed` makes the k-means++
    /// initialisation reproducible (see [`crate::schedule::fit_seed`]).
    pub fn fit_options(&self, dof: usize, seed: u64) -> FitOptions {
        FitOptions {
            k_max: self.k_max_for(dof),
            selection: self.k_selection,
            max_iters: self.em_max_iters,
            tol: self.em_tol,
            reg_covar: self.reg_covar,
            seed,
        }
    }

    /// The number of random actions in round `round`: all of M in round 0,
    /// `round(eps * M)` (half away from zero, in f64) afterwards.
    pub fn random_count(&self, round: u32) -> usize {
        let m = self.actions_per_round;
        if round == 0 {
            m
        } else {
            ((f64::from(self.eps) * m as f64).round() as usize).min(m)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_partial_files_fill_in() {
        assert_eq!(SamplerConfig::default().validate(), Ok(()));
        let c: SamplerConfig =
            serde_json::from_str(r#"{"eps": 0.5, "k_selection": {"fixed": 3}}"#).unwrap();
        assert_eq!(c.eps, 0.5);
        assert_eq!(c.k_selection, KSelection::Fixed(3));
        assert_eq!(c.actions_per_round, 32);
        let c: SamplerConfig = serde_json::from_str(r#"{"k_selection": "bic"}"#).unwrap();
        assert_eq!(c.k_selection, KSelection::Bic);
        assert!(serde_json::from_str::<SamplerConfig>(r#"{"epsilon": 0.5}"#).is_err());
        assert_eq!(c.k_max_for(2), 5);
    }

    #[test]
    fn bad_fields_are_named() {
        let field = |c: SamplerConfig| match c.validate() {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("expected an error, got {other:?}"),
        };
        let d = SamplerConfig::default;
        assert_eq!(field(SamplerConfig { eps: 1.5, ..d() }), "eps");
        assert_eq!(
            field(SamplerConfig {
                eps: f32::NAN,
                ..d()
            }),
            "eps"
        );
        assert_eq!(
            field(SamplerConfig {
                actions_per_round: 0,
                ..d()
            }),
            "actions_per_round"
        );
        assert_eq!(
            field(SamplerConfig {
                k_max: Some(0),
                ..d()
            }),
            "k_max"
        );
        let fixed0 = KSelection::Fixed(0);
        assert_eq!(
            field(SamplerConfig {
                k_selection: fixed0,
                ..d()
            }),
            "k_selection"
        );
        assert_eq!(
            field(SamplerConfig {
                em_max_iters: 0,
                ..d()
            }),
            "em_max_iters"
        );
        assert_eq!(field(SamplerConfig { em_tol: 0.0, ..d() }), "em_tol");
        assert_eq!(
            field(SamplerConfig {
                reg_covar: -1.0,
                ..d()
            }),
            "reg_covar"
        );
    }

    #[test]
    fn random_counts_round_eps_m() {
        let c = SamplerConfig {
            actions_per_round: 32,
            eps: 0.2,
            ..Default::default()
        };
        assert_eq!(
            (c.random_count(0), c.random_count(1), c.random_count(7)),
            (32, 6, 6)
        );
        let c = SamplerConfig {
            actions_per_round: 200,
            ..c
        };
        assert_eq!(c.random_count(3), 40);
        let c = SamplerConfig { eps: 1.0, ..c };
        assert_eq!(c.random_count(3), 200);
        let c = SamplerConfig { eps: 0.0, ..c };
        assert_eq!(c.random_count(3), 0);
        // Half rounds away from zero: 0.5 * 7 = 3.5 -> 4.
        let c = SamplerConfig {
            eps: 0.5,
            actions_per_round: 7,
            ..c
        };
        assert_eq!(c.random_count(1), 4);
    }
}
