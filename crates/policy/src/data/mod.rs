//! What the model reads: scene tensors built from any simulator state
//! (agent histories, map pieces, relative poses, training targets) and the
//! sources of scenes for training and evaluation (built-in families at
//! seeds and densities, scenario files).

pub mod scene;
pub mod sources;

pub use scene::{SceneBuilder, SceneTensors};
pub use sources::{BuiltinScenes, FileScenes, SceneSource, scene_of};
