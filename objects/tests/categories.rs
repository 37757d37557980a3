//! The procedural categories: every instance generates, deterministically,
//! with well-formed joints, reachable links, graspable handles and clearly
//! different instances.

use std::collections::{BTreeSet, HashSet};

use actaim_objects::categories::{INSTANCES_PER_CATEGORY, generate};
use actaim_objects::parts::{shape_bounds, shapes_bounds};
use actaim_objects::{Category, JointKind, ObjectSpec};
use glam::Vec3;

fn all(category: Category) -> Vec<ObjectSpec> {
    (0..INSTANCES_PER_CATEGORY)
        .map(|i| generate(category, i).expect("instance below the count generates"))
        .collect()
}

#[test]
fn every_instance_generates_deterministically_with_unique_names() {
    let mut names = HashSet::new();
    for category in Category::ALL {
        for (i, spec) in all(category).into_iter().enumerate() {
            let i = u32::try_from(i).expect("small");
            assert_eq!(spec.name, format!("{}_{}", category.name(), i));
            assert_eq!(spec.category, Some(category));
            assert_eq!(spec.instance, i);
            assert_eq!(
                Some(&spec),
                generate(category, i).as_ref(),
                "{} not deterministic",
                spec.name
            );
            assert!(names.insert(spec.name.clone()), "duplicate {}", spec.name);
        }
        assert!(generate(category, INSTANCES_PER_CATEGORY).is_none());
        assert!(generate(category, u32::MAX).is_none());
    }
}

#[test]
fn joints_are_well_formed_and_links_reachable() {
    for category in Category::ALL {
        for spec in all(category) {
            let n = &spec.name;
            let links: HashSet<&str> = spec.links.iter().map(|l| l.name.as_str()).collect();
            assert_eq!(links.len(), spec.links.len(), "{n}: duplicate link names");
            let joints: HashSet<&str> = spec.joints.iter().map(|j| j.name.as_str()).collect();
            assert_eq!(
                joints.len(),
                spec.joints.len(),
                "{n}: duplicate joint names"
            );
            assert!(spec.dof_count() >= 1, "{n}: no DoF");
            assert!(spec.dof_count() <= 6, "{n}: too many DoFs");
            for j in &spec.joints {
                assert!(links.contains(j.parent.as_str()), "{n}/{}: parent", j.name);
                assert!(links.contains(j.child.as_str()), "{n}/{}: child", j.name);
                assert_ne!(j.child, spec.links[0].name, "{n}: base is a child");
                assert!(j.lower < j.upper, "{n}/{}: limits", j.name);
                assert!(j.damping > 0.0 && j.friction > 0.0, "{n}/{}: feel", j.name);
                assert!(
                    j.damping <= 10.0 && j.friction <= 20.0,
                    "{n}/{}: feel too stiff",
                    j.name
                );
                assert!((j.axis.length() - 1.0).abs() < 1e-5, "{n}/{}: axis", j.name);
                match j.kind {
                    JointKind::Revolute => assert!(j.upper - j.lower <= 3.2, "{n}/{}", j.name),
                    JointKind::Prismatic => assert!(j.upper <= 0.8, "{n}/{}", j.name),
                    JointKind::Fixed => {}
                }
            }
            // Each link but the base is the child of exactly one joint, and
            // every link is reachable from the base.
            for l in &spec.links[1..] {
                let parents = spec.joints.iter().filter(|j| j.child == l.name).count();
                assert_eq!(parents, 1, "{n}/{}: parents", l.name);
                assert!(!l.shapes.is_empty(), "{n}/{}: no shapes", l.name);
                assert!(l.mass_kg > 0.0, "{n}/{}: mass", l.name);
            }
            let mut reached = HashSet::from([spec.links[0].name.as_str()]);
            loop {
                let before = reached.len();
                for j in &spec.joints {
                    if reached.contains(j.parent.as_str()) {
                        reached.insert(j.child.as_str());
                    }
                }
                if reached.len() == before {
                    break;
                }
            }
            assert_eq!(reached.len(), spec.links.len(), "{n}: unreachable links");
        }
    }
}

#[test]
fn objects_have_a_realistic_scale_and_modest_shape_count() {
    for category in Category::ALL {
        for spec in all(category) {
            let n = &spec.name;
            let shapes: usize = spec.links.iter().map(|l| l.shapes.len()).sum();
            assert!(shapes <= 45, "{n}: {shapes} shapes");
            let (lo, hi) = shapes_bounds(&spec.links[0].shapes).expect("base has shapes");
            let size = hi - lo;
            assert!(
                size.max_element() <= 2.2 && size.max_element() >= 0.1,
                "{n}: size {size}"
            );
            assert!(lo.z.abs() < 1e-4, "{n}: bottom at {}", lo.z);
            assert!(hi.x > -0.05 && hi.x < 0.2, "{n}: front at {}", hi.x);
        }
    }
}

/// Every movable part can be grasped: it carries a `handle`, and a handle on
/// a panel stands out of it far enough for a finger to get behind or around.
#[test]
fn movable_parts_are_graspable() {
    for category in Category::ALL {
        for spec in all(category) {
            for l in &spec.links[1..] {
                let who = format!("{}/{}", spec.name, l.name);
                let handles: Vec<_> = l.shapes.iter().filter(|s| s.name == "handle").collect();
                let panels: Vec<_> = l.shapes.iter().filter(|s| s.name == "panel").collect();
                let carrier = l
                    .shapes
                    .iter()
                    .all(|s| s.name == "carrier" || s.name == "cap");
                if carrier {
                    // A hub or carrier under another moving link.
                    assert!(
                        spec.joints.iter().any(|j| j.parent == l.name),
                        "{who}: bare hub"
                    );
                    continue;
                }
                assert!(!handles.is_empty(), "{who}: nothing to grasp");
                if let Some((plo, phi)) = shapes_bounds(panels.iter().copied()) {
                    for h in &handles {
                        let (hlo, hhi) = shape_bounds(h);
                        let out = (hhi - phi).max(plo - hlo).max_element();
                        assert!(out >= 0.03 - 1e-4, "{who}: handle stands out {out}");
                    }
                }
            }
        }
    }
}

/// At rest, no moving part touches another link (but its own parent): the
/// bounds of their shapes keep apart, so joint friction cannot lock them.
#[test]
fn moving_parts_clear_everything_at_rest() {
    for category in Category::ALL {
        for spec in all(category) {
            // Object-coordinate bounds of every shape, with its link.
            let mut placed = Vec::new();
            for l in &spec.links {
                let mut at = Vec3::ZERO;
                let mut link = l.name.as_str();
                while let Some(j) = spec.joints.iter().find(|j| j.child == link) {
                    at += j.origin.xyz;
                    link = j.parent.as_str();
                }
                for s in &l.shapes {
                    let (lo, hi) = shape_bounds(s);
                    placed.push((l.name.as_str(), s.name.as_str(), lo + at, hi + at));
                }
            }
            let related = |a: &str, b: &str| {
                spec.joints
                    .iter()
                    .any(|j| (j.parent == a && j.child == b) || (j.parent == b && j.child == a))
            };
            for (i, (la, na, loa, hia)) in placed.iter().enumerate() {
                for (lb, nb, lob, hib) in &placed[i + 1..] {
                    if la == lb || related(la, lb) {
                        continue;
                    }
                    let overlap = hia.min(*hib) - loa.max(*lob);
                    assert!(
                        overlap.min_element() < 0.001,
                        "{}: {la}/{na} touches {lb}/{nb} by {overlap}",
                        spec.name
                    );
                }
            }
        }
    }
}

fn signature(spec: &ObjectSpec) -> String {
    let joints: Vec<String> = spec
        .dofs()
        .map(|j| {
            let a = j.axis;
            format!("{:?}({:.0},{:.0},{:.0})", j.kind, a.x, a.y, a.z)
        })
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let count = |name: &str| {
        spec.links
            .iter()
            .flat_map(|l| &l.shapes)
            .filter(|s| s.name == name)
            .count()
    };
    format!(
        "{} {} handles={} posts={}",
        spec.dof_count(),
        joints.join(" "),
        count("handle"),
        count("handle_post")
    )
}

#[test]
fn instances_are_clearly_different() {
    for category in Category::ALL {
        let specs = all(category);
        let structural: BTreeSet<String> = specs.iter().map(signature).collect();
        assert!(
            structural.len() >= 4,
            "{category}: only {} structures: {structural:?}",
            structural.len()
        );
        let kinds: BTreeSet<(usize, usize)> = specs
            .iter()
            .map(|s| {
                let rev = s.dofs().filter(|j| j.kind == JointKind::Revolute).count();
                (rev, s.dof_count() - rev)
            })
            .collect();
        assert!(kinds.len() >= 2, "{category}: DoF kinds {kinds:?}");
    }
}
