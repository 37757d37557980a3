//! The depth camera of actaim (owned by the camera work).
pub mod scene;
pub use scene::{RenderItem, RenderScene, LABEL_BACKGROUND};
