//! The learning rate over a run: constant, then a straight fall towards
//! zero over the last `decay_epochs` epochs (a warmup-stable-decay schedule
//! without the warmup).
//!
//! Why it exists: our runs are a few hundred Adam steps, and annealing at
//! the end of a short run often helps. Here it did not: on the validation
//! split ActAIM lost 6 points of ssr with it (README, Training), so the
//! runs' default is 0 (constant); the option stays for that ablation.
//!
//! The fall is counted in optimizer steps. An epoch's length is not known
//! before the loader has streamed it once, so the fall starts after the
//! first epoch at the earliest and takes the first epoch's step count as
//! the length of the others (a pass over the same samples). A one-epoch run
//! stays constant.

/// The learning rate of each step of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    base: f64,
    /// The first epoch (0-based) whose steps decay.
    decay_from: u32,
    /// Epochs of the fall.
    decay_epochs: u32,
}

impl Schedule {
    /// `base` for every step of a run of `epochs`, falling to zero over the
    /// last `decay_epochs` of them (at most all but the first).
    pub fn new(base: f64, epochs: u32, decay_epochs: u32) -> Self {
        let decay_epochs = decay_epochs.min(epochs.saturating_sub(1));
        Self {
            base,
            decay_from: epochs - decay_epochs,
            decay_epochs,
        }
    }

    /// The rate of step `step` (0-based) of epoch `epoch` (0-based), given
    /// the first epoch's step count (`None` while it runs: no fall starts
    /// before it ends). Steps past the planned end (an epoch with a few more
    /// batches than the first) keep the last planned step's rate, which is
    /// never zero.
    pub fn lr(&self, epoch: u32, step: u64, first_epoch_steps: Option<u64>) -> f64 {
        let Some(per_epoch) = first_epoch_steps.filter(|&n| n > 0) else {
            return self.base;
        };
        if self.decay_epochs == 0 || epoch < self.decay_from {
            return self.base;
        }
        let span = f64::from(self.decay_epochs) * per_epoch as f64;
        let into = f64::from(epoch - self.decay_from) * per_epoch as f64 + step as f64;
        self.base * (1.0 - into.min(span - 1.0) / span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_without_decay() {
        let s = Schedule::new(1e-3, 4, 0);
        for e in 0..4 {
            assert_eq!(s.lr(e, 7, Some(10)), 1e-3);
        }
    }

    #[test]
    fn falls_linearly_over_the_last_epochs() {
        let s = Schedule::new(1e-3, 3, 2);
        assert_eq!(s.lr(0, 9, None), 1e-3);
        assert_eq!(s.lr(1, 0, Some(10)), 1e-3);
        assert!((s.lr(1, 10, Some(10)) - 0.5e-3).abs() < 1e-15);
        assert!((s.lr(2, 0, Some(10)) - 0.5e-3).abs() < 1e-15);
        assert!((s.lr(2, 9, Some(10)) - 0.05e-3).abs() < 1e-15);
        // A longer epoch than the first keeps the last planned rate.
        assert!((s.lr(2, 12, Some(10)) - 0.05e-3).abs() < 1e-15);
    }

    #[test]
    fn keeps_the_first_epoch_constant() {
        // Asked to decay over every epoch, it decays over all but the first.
        let s = Schedule::new(2.0, 2, 5);
        assert_eq!(s.lr(0, 3, None), 2.0);
        assert_eq!(s.lr(1, 0, Some(4)), 2.0);
        assert_eq!(s.lr(1, 2, Some(4)), 1.0);
        // One epoch: nothing to decay over.
        assert_eq!(Schedule::new(2.0, 1, 1).lr(0, 3, Some(4)), 2.0);
    }
}
