//! What the camera sees: a flat list of shapes placed in the world, each with
//! a label. The simulator builds it from its physics world; the camera needs
//! nothing else, so this crate never depends on rapier.

use parry3d::math::Pose;
use parry3d::shape::SharedShape;

/// The label of a pixel whose ray hit nothing.
pub const LABEL_BACKGROUND: u16 = 0;
/// actaim's label of the gripper's pixels.
pub const LABEL_GRIPPER: u16 = 1;
/// actaim's label of object pixels in an observation. The simulator renders
/// one label per object link (`LABEL_OBJECT + link`, ground truth) and
/// collapses them to this one before anything reaches the learner: a depth
/// camera with a foreground mask sees the object, not its parts.
pub const LABEL_OBJECT: u16 = 2;

/// One shape to render.
#[derive(Clone)]
pub struct RenderItem {
    /// The shape, in its local frame.
    pub shape: SharedShape,
    /// Where the shape is: `world_from_shape`.
    pub world_from_shape: Pose,
    /// The caller's label for pixels that see this shape (never 0).
    pub label: u16,
}

/// A scene to render: every shape the camera may see.
#[derive(Clone, Default)]
pub struct RenderScene {
    /// The shapes.
    pub items: Vec<RenderItem>,
}
