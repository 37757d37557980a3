//! A task's round batches: counts, origins, snapping, determinism.

use actaim_sampler::action::{approach_axis, direction, point, rotation};
use actaim_sampler::schedule::{clean_draw, round_seed};
use actaim_sampler::{
    Action, Error, Gmm, Origin, SamplerConfig, VisibleSurface, refit, round_batch,
};
use glam::Vec3;

/// A curved patch of ~600 points seen from +x.
fn surface() -> VisibleSurface {
    let pts = (0..30)
        .flat_map(|i| {
            (0..20).map(move |j| {
                let (u, v) = (i as f32 / 29.0, j as f32 / 19.0);
                Vec3::new(0.4 + 0.1 * (3.0 * u).sin(), u - 0.5, 0.3 + 0.6 * v)
            })
        })
        .collect();
    VisibleSurface::new(pts, Vec3::new(2.0, 0.0, 1.0)).expect("a valid surface")
}

/// Successes clustered in two regions of the patch, with two orientations.
fn successes(surface: &VisibleSurface) -> Vec<Action> {
    let pts = surface.points();
    let mut out = Vec::new();
    for (i, p) in pts.iter().enumerate().filter(|(i, _)| i % 7 == 0) {
        let (q, f) = if p.y < 0.0 {
            ([0.0, 0.707, 0.0, 0.707], [0.0, 0.0, 1.0])
        } else {
            ([0.5, 0.5, 0.5, 0.5], [-1.0, 0.0, 0.0])
        };
        let jitter = (i % 5) as f32 * 0.01;
        out.push([
            q[0] + jitter,
            q[1],
            q[2],
            q[3],
            p.x,
            p.y,
            p.z,
            f[0],
            f[1] + jitter,
            f[2],
        ]);
    }
    out
}

fn config(m: usize, eps: f32) -> SamplerConfig {
    SamplerConfig {
        actions_per_round: m,
        eps,
        seed: 99,
        ..Default::default()
    }
}

fn assert_valid(batch: &[actaim_sampler::PlannedAction], surface: &VisibleSurface) {
    for planned in batch {
        let a = &planned.action;
        assert!(a.iter().all(|v| v.is_finite()), "{a:?}");
        assert!(
            (rotation(a).length() - 1.0).abs() < 1e-5,
            "q not unit: {a:?}"
        );
        assert!(
            (direction(a).length() - 1.0).abs() < 1e-5,
            "F not unit: {a:?}"
        );
        assert!(
            surface.points().contains(&point(a)),
            "point not a visible point: {a:?}"
        );
    }
}

#[test]
fn round_zero_is_all_random_and_faces_the_surface() {
    let s = surface();
    let c = config(32, 0.2);
    let batch = round_batch(&c, &s, 5, 0, None).unwrap();
    assert_eq!(batch.len(), 32);
    assert!(batch.iter().all(|p| p.origin == Origin::Random));
    assert_valid(&batch, &s);
    for p in &batch {
        let into = point(&p.action) - s.eye();
        assert!(approach_axis(&p.action).dot(into) >= -1e-5);
    }
}

#[test]
fn later_rounds_split_eps_m_exactly() {
    let s = surface();
    let succ = successes(&s);
    for (m, eps, want_random) in [
        (32, 0.2, 6),
        (200, 0.2, 40),
        (10, 0.0, 0),
        (10, 1.0, 10),
        (7, 0.5, 4),
    ] {
        let c = config(m, eps);
        let gmm = refit(&c, 1, 5, 0, &succ).unwrap().expect("a mixture");
        let batch = round_batch(&c, &s, 5, 1, Some(&gmm)).unwrap();
        assert_eq!(batch.len(), m);
        let random = batch.iter().filter(|p| p.origin == Origin::Random).count();
        assert_eq!(random, want_random, "M = {m}, eps = {eps}");
        for p in &batch {
            if let Origin::Gmm { component } = p.origin {
                assert!(component < gmm.k());
            }
        }
        assert_valid(&batch, &s);
        // Without a mixture the round is all random.
        let batch = round_batch(&c, &s, 5, 1, None).unwrap();
        assert!(batch.iter().all(|p| p.origin == Origin::Random));
        // Round 0 stays random even when handed a mixture.
        let batch = round_batch(&c, &s, 5, 0, Some(&gmm)).unwrap();
        assert!(batch.iter().all(|p| p.origin == Origin::Random));
    }
}

#[test]
fn gmm_actions_concentrate_where_the_successes_are() {
    let s = surface();
    let succ = successes(&s);
    let c = config(400, 0.0);
    let gmm = refit(&c, 1, 5, 0, &succ).unwrap().unwrap();
    let batch = round_batch(&c, &s, 5, 1, Some(&gmm)).unwrap();
    // Successes pair y < 0 with F = +z and y > 0 with F = -x: the draws do too.
    let consistent = batch
        .iter()
        .filter(|p| {
            let (pt, f) = (point(&p.action), direction(&p.action));
            if pt.y < 0.0 { f.z > 0.7 } else { f.x < -0.7 }
        })
        .count();
    assert!(
        consistent > 360,
        "only {consistent} of 400 draws follow the successes"
    );
}

#[test]
fn snapping_lands_exactly_on_the_nearest_visible_point() {
    let s = surface();
    let raw: Action = [0.0, 0.0, 0.0, 2.0, 0.47, 0.013, 0.61, 0.0, 3.0, 0.0];
    let a = clean_draw(&raw, &s).unwrap();
    let p = point(&a);
    assert!(s.points().contains(&p));
    let q = point(&raw);
    let best = s
        .points()
        .iter()
        .map(|x| x.distance(q))
        .fold(f32::INFINITY, f32::min);
    assert_eq!(p.distance(q), best);
    assert_eq!(rotation(&a).w, 1.0);
    assert_eq!(direction(&a), Vec3::Y);
    // A zero quaternion or F is refused, so it gets redrawn.
    assert!(clean_draw(&[0.0; 10], &s).is_none());
    let no_f: Action = [0.0, 0.0, 0.0, 1.0, 0.4, 0.0, 0.5, 0.0, 0.0, 1e-6];
    assert!(clean_draw(&no_f, &s).is_none());
}

#[test]
fn same_seed_same_batch_other_seed_task_or_round_differ() {
    let s = surface();
    let c = config(32, 0.2);
    let gmm = refit(&c, 1, 5, 0, &successes(&s)).unwrap().unwrap();
    let batch =
        |c: &SamplerConfig, task, round| round_batch(c, &s, task, round, Some(&gmm)).unwrap();
    assert_eq!(batch(&c, 5, 1), batch(&c, 5, 1));
    assert_ne!(batch(&c, 5, 1), batch(&c, 6, 1));
    assert_ne!(batch(&c, 5, 1), batch(&c, 5, 2));
    assert_ne!(
        batch(&c, 5, 1),
        batch(
            &SamplerConfig {
                seed: 100,
                ..c.clone()
            },
            5,
            1
        )
    );
    assert_ne!(round_seed(1, 2, 3), round_seed(1, 3, 2));
    // The refit is deterministic too, and survives a serde round trip.
    let again = refit(&c, 1, 5, 0, &successes(&s)).unwrap().unwrap();
    assert_eq!(gmm.means(), again.means());
    let stored: Gmm = serde_json::from_str(&serde_json::to_string(&gmm).unwrap()).unwrap();
    let from_stored = round_batch(&c, &s, 5, 1, Some(&stored)).unwrap();
    let origins =
        |b: &[actaim_sampler::PlannedAction]| b.iter().map(|p| p.origin).collect::<Vec<_>>();
    assert_eq!(origins(&from_stored), origins(&batch(&c, 5, 1)));
}

/// A coordinator counts a task's successes in commit order, which follows
/// the workers' timing: the refit must not see it.
#[test]
fn the_refit_depends_on_the_successes_not_their_order() {
    let s = surface();
    let c = config(32, 0.2);
    let forward = successes(&s);
    let mut reversed = forward.clone();
    reversed.reverse();
    let mut interleaved: Vec<Action> = forward.iter().step_by(2).copied().collect();
    interleaved.extend(forward.iter().skip(1).step_by(2).copied());
    let fit = |succ: &[Action]| refit(&c, 1, 5, 1, succ).unwrap().unwrap();
    let a = fit(&forward);
    for other in [&reversed, &interleaved] {
        let b = fit(other);
        assert_eq!(a.k(), b.k());
        assert_eq!(a.means(), b.means());
        assert_eq!(a.weights(), b.weights());
        assert_eq!(
            round_batch(&c, &s, 5, 2, Some(&a)).unwrap(),
            round_batch(&c, &s, 5, 2, Some(&b)).unwrap()
        );
    }
}

#[test]
fn bad_inputs_are_errors() {
    assert_eq!(
        VisibleSurface::new(vec![], Vec3::ZERO).unwrap_err(),
        Error::NoVisiblePoints
    );
    assert!(matches!(
        VisibleSurface::new(vec![Vec3::ZERO, Vec3::NAN], Vec3::ZERO),
        Err(Error::NotFinite {
            what: "visible point",
            index: 1
        })
    ));
    let s = surface();
    let bad = SamplerConfig {
        eps: 2.0,
        ..Default::default()
    };
    assert!(matches!(
        round_batch(&bad, &s, 0, 0, None),
        Err(Error::InvalidConfig { field: "eps", .. })
    ));
    assert_eq!(
        refit(&SamplerConfig::default(), 1, 0, 0, &[])
            .unwrap()
            .map(|g| g.k()),
        None
    );
}
