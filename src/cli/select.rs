//! Arguments that pick an object: a library (category, instance) or a URDF.

use std::path::PathBuf;

use actaim_objects::library::object;
use actaim_objects::{Category, Front};
use actaim_sim::{ObjectModel, SimConfig};
use anyhow::bail;
use clap::Args;
use glam::Vec3;

/// Which object, which state, which view.
#[derive(Args, Debug, Clone)]
pub struct ObjectArgs {
    /// Library category (e.g. door, storage_furniture).
    #[arg(long, conflicts_with = "urdf")]
    pub category: Option<Category>,
    /// Instance within the category (0-7).
    #[arg(long, default_value_t = 0)]
    pub instance: u32,
    /// A URDF file instead of a library object (e.g. a PartNet-Mobility
    /// folder's mobility.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// With --urdf: where its front faces in the URDF frame (+x, -x, +y, -y;
    /// default: -x for PartNet-Mobility, else +x).
    #[arg(long, requires = "urdf")]
    pub front: Option<Front>,
    /// Initial state (0-3; 0 is closed).
    #[arg(long, default_value_t = 0)]
    pub state: u32,
    /// Camera view (0-4: -45, -22.5, 0, 22.5, 45 degrees around the front).
    #[arg(long, default_value_t = 2)]
    pub view: usize,
}

impl ObjectArgs {
    /// Loads the object's model.
    pub fn model(&self, config: &SimConfig) -> anyhow::Result<ObjectModel> {
        match (&self.category, &self.urdf) {
            (Some(c), None) => {
                let spec = object(*c, self.instance)?;
                Ok(ObjectModel::from_spec(&spec, config)?)
            }
            // The error names the file already.
            (None, Some(path)) => Ok(ObjectModel::from_urdf_file_facing(
                path, self.front, config,
            )?),
            _ => bail!("name an object: --category C [--instance I], or --urdf PATH"),
        }
    }
}

/// Parses "x,y,z".
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, z] = parts.as_slice() else {
        return Err(format!("expected x,y,z, got '{s}'"));
    };
    let num = |t: &str| t.parse::<f32>().map_err(|e| format!("'{t}' in '{s}': {e}"));
    Ok(Vec3::new(num(x)?, num(y)?, num(z)?))
}

/// Parses "x,y,z,w".
pub fn parse_quat(s: &str) -> Result<glam::Quat, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, z, w] = parts.as_slice() else {
        return Err(format!("expected x,y,z,w, got '{s}'"));
    };
    let num = |t: &str| t.parse::<f32>().map_err(|e| format!("'{t}' in '{s}': {e}"));
    Ok(glam::Quat::from_xyzw(num(x)?, num(y)?, num(z)?, num(w)?))
}
