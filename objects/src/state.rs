//! The four deterministic initial states of every object.
//!
//! State 0 is the rest state (every DoF at its lower limit: closed). States
//! 1-3 put DoF `j` at a fixed fraction of its range, rotated by DoF index so
//! that multi-DoF objects mix open and closed parts. The public ActAIM code
//! also uses 4 discrete levels per DoF.

/// Number of initial states per instance.
pub const STATES_PER_INSTANCE: u32 = 4;

/// The fractions used by states 1-3. They stop at 0.8 so that both modes of a
/// DoF stay feasible (a 10 % move remains possible either way).
const OPEN_LEVELS: [f32; 3] = [0.3, 0.55, 0.8];

/// Normalized position (0 = lower limit, 1 = upper) of DoF `dof` in `state`.
pub fn dof_fraction(state: u32, dof: usize) -> f32 {
    if state == 0 {
        return 0.0;
    }
    let level = (state as usize - 1 + dof) % OPEN_LEVELS.len();
    OPEN_LEVELS[level]
}

/// Normalized positions of all `dof_count` DoFs in `state`.
pub fn state_fractions(state: u32, dof_count: usize) -> Vec<f32> {
    (0..dof_count).map(|dof| dof_fraction(state, dof)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_zero_is_closed_and_others_differ() {
        assert_eq!(state_fractions(0, 3), vec![0.0, 0.0, 0.0]);
        assert_eq!(state_fractions(1, 3), vec![0.3, 0.55, 0.8]);
        assert_eq!(state_fractions(3, 2), vec![0.8, 0.3]);
        for s in 1..STATES_PER_INSTANCE {
            assert_ne!(state_fractions(s, 1), state_fractions(0, 1));
        }
    }
}
