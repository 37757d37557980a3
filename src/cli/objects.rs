//! `actaim objects`: list the library, render an object, export and load URDF.

use std::path::PathBuf;

use actaim_camera::{save_depth_colormap_png, save_depth_png16};
use actaim_objects::folder::summarize_folder;
use actaim_objects::library::{all_objects, object, summaries};
use actaim_objects::urdf_export::export_urdf;
use actaim_objects::{Category, Front};
use actaim_sim::{Framing, ObjectModel, ObserveConfig, Scene, SimConfig, observe};
use clap::{Args, Subcommand};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};

use super::select::ObjectArgs;

#[derive(Subcommand, Debug)]
pub enum ObjectsCommand {
    /// A table of categories, instances, DoFs, modes and splits.
    List {
        /// One JSON array instead of the table.
        #[arg(long)]
        json: bool,
        /// List a folder of your own URDF objects instead (one sub-folder
        /// per object, PartNet-Mobility's layout).
        #[arg(long)]
        urdf_dir: Option<PathBuf>,
    },
    /// Render one object, state and view to a depth picture.
    Render(RenderArgs),
    /// Write objects as URDF (DIR/<name>/mobility.urdf).
    ExportUrdf {
        /// Only this category (default: the whole library).
        #[arg(long)]
        category: Option<Category>,
        /// Only this instance (with --category).
        #[arg(long, requires = "category")]
        instance: Option<u32>,
        /// Output folder.
        dir: PathBuf,
    },
    /// Load and validate a URDF; print its joints.
    LoadUrdf {
        /// The URDF file.
        path: PathBuf,
        /// Where the object's front faces in its URDF frame (+x, -x, +y,
        /// -y); default: by the rule of the placement docs (-x for
        /// PartNet-Mobility, else +x).
        #[arg(long)]
        front: Option<Front>,
    },
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    object: ObjectArgs,
    /// Colour-mapped depth picture (PNG).
    #[arg(long)]
    out: PathBuf,
    /// Also the 16-bit depth in millimetres (PNG).
    #[arg(long)]
    depth16: Option<PathBuf>,
    /// Also the object's point cloud (PLY).
    #[arg(long)]
    ply: Option<PathBuf>,
    /// Image side in pixels (8-4096).
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(8..=4096))]
    size: u32,
}

pub fn run(cmd: ObjectsCommand) -> anyhow::Result<()> {
    match cmd {
        ObjectsCommand::List {
            json,
            urdf_dir: Some(dir),
        } => list_folder(&dir, json),
        ObjectsCommand::List { json, .. } => list(json),
        ObjectsCommand::Render(a) => render(&a),
        ObjectsCommand::ExportUrdf {
            category,
            instance,
            dir,
        } => export(category, instance, &dir),
        ObjectsCommand::LoadUrdf { path, front } => load(&path, front),
    }
}

fn list(json: bool) -> anyhow::Result<()> {
    let rows = summaries();
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    let mut table = Table::new();
    table.load_preset(UTF8_FULL_CONDENSED);
    table.set_header([
        "category",
        "instance",
        "name",
        "states",
        "dofs",
        "modes",
        "joints",
        "split by state",
    ]);
    for r in &rows {
        let splits: Vec<&str> = r.split.iter().map(|s| s.name()).collect();
        table.add_row([
            r.category.to_string(),
            r.instance.to_string(),
            r.name.clone(),
            r.states.to_string(),
            r.dofs.to_string(),
            r.modes.to_string(),
            r.joints.join(" "),
            splits.join(" "),
        ]);
    }
    println!("{table}");
    println!(
        "{} objects, {} with their states",
        rows.len(),
        rows.iter().map(|r| r.states as usize).sum::<usize>()
    );
    Ok(())
}

fn list_folder(dir: &std::path::Path, json: bool) -> anyhow::Result<()> {
    let rows = summarize_folder(dir)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    let mut table = Table::new();
    table.load_preset(UTF8_FULL_CONDENSED);
    table.set_header([
        "id",
        "model_cat",
        "category",
        "links",
        "meshes",
        "dofs",
        "modes",
        "joints",
    ]);
    for r in &rows {
        table.add_row([
            r.id.clone(),
            r.model_cat.clone(),
            r.category.map_or("-".into(), |c| c.to_string()),
            r.links.to_string(),
            r.meshes.to_string(),
            r.dofs.to_string(),
            r.modes.to_string(),
            r.joints.join(", "),
        ]);
    }
    println!("{table}");
    println!(
        "{} objects, {} DoFs, {} modes in {}",
        rows.len(),
        rows.iter().map(|r| r.dofs).sum::<usize>(),
        rows.iter().map(|r| r.modes).sum::<usize>(),
        dir.display()
    );
    Ok(())
}

fn render(a: &RenderArgs) -> anyhow::Result<()> {
    let sim = SimConfig::default();
    let mut obs = ObserveConfig::default();
    obs.camera.width = a.size;
    obs.camera.height = a.size;
    let model = a.object.model(&sim)?;
    let scene = Scene::new(&model, a.object.state, &sim)?;
    let framing = Framing::of(&model, &sim, &obs)?;
    let o = observe(&scene, &framing, a.object.view, &[a.object.view], &obs)?;
    save_depth_colormap_png(&a.out, &o.depth)?;
    println!(
        "{}: {} object pixels -> {}",
        model.spec.name,
        o.depth.hit_count(),
        a.out.display()
    );
    if let Some(p) = &a.depth16 {
        save_depth_png16(p, &o.depth)?;
        println!("16-bit depth (mm) -> {}", p.display());
    }
    if let Some(p) = &a.ply {
        o.cloud.write_ply(p)?;
        println!("{} points -> {}", o.cloud.len(), p.display());
    }
    Ok(())
}

fn export(
    category: Option<Category>,
    instance: Option<u32>,
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    let specs = match (category, instance) {
        (Some(c), Some(i)) => vec![object(c, i)?],
        (Some(c), None) => all_objects()
            .into_iter()
            .filter(|s| s.category == Some(c))
            .collect(),
        _ => all_objects(),
    };
    for spec in &specs {
        let path = export_urdf(spec, dir)?;
        tracing::debug!(path = %path.display(), "wrote");
    }
    println!("wrote {} URDF files under {}", specs.len(), dir.display());
    Ok(())
}

fn load(path: &std::path::Path, front: Option<Front>) -> anyhow::Result<()> {
    let sim = SimConfig::default();
    let started = std::time::Instant::now();
    let model = ObjectModel::from_urdf_file_facing(path, front, &sim)?;
    let load_s = started.elapsed().as_secs_f64();
    let scene = Scene::new(&model, 0, &sim)?;
    let spec = &model.spec;
    println!(
        "{}: {} links, {} joints, {} DoFs",
        spec.name,
        spec.links.len(),
        spec.joints.len(),
        spec.dof_count()
    );
    let mut table = Table::new();
    table.load_preset(UTF8_FULL_CONDENSED);
    table.set_header([
        "joint", "type", "parent", "child", "lower", "upper", "damping", "friction",
    ]);
    for j in &spec.joints {
        table.add_row([
            j.name.clone(),
            format!("{:?}", j.kind).to_lowercase(),
            j.parent.clone(),
            j.child.clone(),
            format!("{:.3}", j.lower),
            format!("{:.3}", j.upper),
            format!("{:.2}", j.damping),
            format!("{:.2}", j.friction),
        ]);
    }
    println!("{table}");
    let masses: Vec<String> = spec
        .links
        .iter()
        .filter(|l| spec.joints.iter().any(|j| j.child == l.name && j.is_dof()))
        .map(|l| format!("{} {:.2} kg", l.name, l.mass_kg))
        .collect();
    println!("moving links: {}", masses.join(", "));
    if let Some(p) = &model.placement {
        let t = model.world_from_urdf.translation;
        println!(
            "placement: front {} in the URDF frame ({} rule), turned {:.0} deg about z, shifted by ({:.3}, {:.3}, {:.3}) m",
            p.front,
            p.rule,
            p.front.yaw_to_plus_x().to_degrees(),
            t.x,
            t.y,
            t.z
        );
    }
    let (lo, hi) = scene.seen_bounds();
    println!("bounds (closed, as seen): {lo:.3} .. {hi:.3}");
    println!("loaded in {load_s:.2} s");
    Ok(())
}
