//! Hand-written `prost` messages for the Sim Agents submission protos
//! (proto2, `sim_agents_submission.proto`, package `waymo.open_dataset`);
//! field numbers as in `shared/docs/wosac.md`. The trajectory arrays are
//! `[packed = true]` in the `.proto` and written packed; the decoder
//! accepts both encodings, as protobuf requires.

#![allow(missing_docs)]

/// `SimAgentsChallengeSubmission`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SimAgentsChallengeSubmission {
    #[prost(message, repeated, tag = "1")]
    pub scenario_rollouts: Vec<ScenarioRollouts>,
    /// 0 unknown, 1 sim agents submission.
    #[prost(int32, tag = "2")]
    pub submission_type: i32,
    #[prost(string, tag = "3")]
    pub account_name: String,
    #[prost(string, tag = "4")]
    pub unique_method_name: String,
    #[prost(string, repeated, tag = "5")]
    pub authors: Vec<String>,
    #[prost(string, tag = "6")]
    pub affiliation: String,
    #[prost(string, tag = "7")]
    pub description: String,
    #[prost(string, tag = "8")]
    pub method_link: String,
    #[prost(bool, tag = "9")]
    pub uses_lidar_data: bool,
    #[prost(bool, tag = "10")]
    pub uses_camera_data: bool,
    #[prost(bool, tag = "11")]
    pub uses_public_model_pretraining: bool,
    #[prost(string, tag = "12")]
    pub num_model_parameters: String,
    #[prost(string, repeated, tag = "13")]
    pub public_model_names: Vec<String>,
    #[prost(bool, tag = "14")]
    pub acknowledge_complies_with_closed_loop_requirement: bool,
}

/// `ScenarioRollouts`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct ScenarioRollouts {
    #[prost(string, tag = "1")]
    pub scenario_id: String,
    #[prost(message, repeated, tag = "2")]
    pub joint_scenes: Vec<JointScene>,
}

/// `JointScene`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct JointScene {
    #[prost(message, repeated, tag = "1")]
    pub simulated_trajectories: Vec<SimulatedTrajectory>,
}

/// `SimulatedTrajectory`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SimulatedTrajectory {
    #[prost(float, repeated, packed = "true", tag = "2")]
    pub center_x: Vec<f32>,
    #[prost(float, repeated, packed = "true", tag = "3")]
    pub center_y: Vec<f32>,
    #[prost(float, repeated, packed = "true", tag = "4")]
    pub center_z: Vec<f32>,
    #[prost(float, repeated, packed = "true", tag = "5")]
    pub heading: Vec<f32>,
    #[prost(int32, tag = "6")]
    pub object_id: i32,
    #[prost(float, repeated, packed = "true", tag = "7")]
    pub width: Vec<f32>,
    #[prost(float, repeated, packed = "true", tag = "8")]
    pub length: Vec<f32>,
    #[prost(float, repeated, packed = "true", tag = "9")]
    pub height: Vec<f32>,
    #[prost(int32, tag = "10")]
    pub object_type: i32,
    #[prost(bool, repeated, packed = "true", tag = "11")]
    pub valid: Vec<bool>,
}
