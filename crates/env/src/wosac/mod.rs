//! Waymo Open Sim Agents Challenge (WOSAC): submissions and the realism
//! metrics, following the official implementation's `f32` arithmetic and
//! quirks (`shared/docs/wosac.md`).
//!
//! - [`proto`]: the submission protos as `prost` messages;
//! - [`submission`]: reading, writing and the official validity checks;
//! - [`scene`]: what the metrics read of a scenario, and rollouts as
//!   91-step joint scenes;
//! - [`config`]: the 2024, 2025 and testdata metrics configs;
//! - [`kinematics`]: speeds and accelerations, and their validity;
//! - [`interaction`]: distances between rounded boxes, collisions;
//! - [`ttc`]: time to collision with the object in front;
//! - [`road_edges`]: signed distance to the road edge, off-road;
//! - [`traffic_lights`]: red-light violations;
//! - [`features`]: every feature of one joint scene;
//! - [`estimators`]: the histogram and Bernoulli estimators;
//! - [`metrics`]: a scenario's metrics, the meta-metric, its buckets and
//!   the dataset aggregate.

pub mod config;
pub mod estimators;
pub mod features;
pub mod interaction;
pub mod kinematics;
pub mod metrics;
pub mod proto;
pub mod road_edges;
pub mod scene;
pub mod submission;
pub mod traffic_lights;
pub mod ttc;

pub use config::MetricsConfig;
pub use metrics::{
    BucketedMetrics, SimAgentMetrics, aggregate, bucketed, scenario_metrics, score_submission,
};
pub use scene::{LogScene, Sample, read_log_scenes, read_log_scenes_at};
pub use submission::{
    ROLLOUTS, SIM_STEPS, Submission, decode_submission, encode_submission, read_submission,
    validate_rollouts, write_submission,
};
