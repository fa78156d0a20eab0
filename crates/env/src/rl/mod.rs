//! Reinforcement-learning environments over the simulator: ego-centric
//! observations, rewards and terminations per controlled agent, one scene
//! ([`MultiAgentEnv`]) or many stepped together with automatic resets
//! ([`VecEnv`]). The Python PettingZoo / Gymnasium layer sits on these.
//!
//! - [`config`]: observation, reward and termination settings;
//! - [`spec`]: the same settings by name, as configs and the Python layer spell them;
//! - [`map_chunks`]: map polylines cut into fixed-size pieces for observations;
//! - [`observation`]: the observation layout, its bounds, and its computation;
//! - [`actions`]: scaling of normalised actions to the dynamics model's units;
//! - [`multi_agent`]: one scene;
//! - [`vector`]: a batch of scenes.

pub mod actions;
pub mod config;
pub mod map_chunks;
pub mod multi_agent;
pub mod observation;
mod prepared;
pub mod spec;
pub mod vector;

pub use actions::ActionScale;
pub use config::{EnvConfig, ObsConfig, RewardConfig, TerminationConfig, limits};
pub use map_chunks::{Candidate, ChunkKind, MapChunks};
pub use multi_agent::{INFO_IS_FLAG, INFO_NAMES, MultiAgentEnv, STATE_FEATURES};
pub use observation::ObsLayout;
pub use spec::EnvSpec;
pub use vector::{SceneSnapshot, VecEnv};
