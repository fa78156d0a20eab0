//! Sim Agents submissions: read and write `SimAgentsChallengeSubmission`
//! files, and the official validity checks of one scenario's rollouts
//! (`submission_specs.validate_scenario_rollouts`): exactly 32 joint
//! scenes, each holding exactly the scenario's sim agents (the tracks valid
//! at the current step), each with 80 finite values of x, y, z and heading.
//!
//! Coordinates stay as submitted: global metres, `f32` as on the wire
//! (the scenario model is re-centred; add its origin to compare).

use std::path::Path;

use prost::Message;

use super::proto as pb;
use super::scene::LogScene;
use crate::error::{Error, Result};

/// Joint scenes (rollouts) per scenario in a valid submission.
pub const ROLLOUTS: usize = 32;
/// Simulated steps per trajectory (8 s at 10 Hz after the current step).
pub const SIM_STEPS: usize = 80;
/// Largest submission file read (bytes): the official test submission of
/// one scenario is 2 MB; a 44,920-scenario test-set shard stays far below.
pub const MAX_SUBMISSION_BYTES: u64 = 4 << 30;

/// A submission: its metadata as read, and one [`pb::ScenarioRollouts`]
/// per scenario.
pub type Submission = pb::SimAgentsChallengeSubmission;

/// Decodes a serialized submission; `file` names it in errors.
pub fn decode_submission(bytes: &[u8], file: &str) -> Result<Submission> {
    Submission::decode(bytes).map_err(|e| Error::Format {
        file: file.to_string(),
        detail: format!("not a SimAgentsChallengeSubmission protobuf: {e}"),
    })
}

/// Serializes a submission.
pub fn encode_submission(submission: &Submission) -> Vec<u8> {
    submission.encode_to_vec()
}

/// Reads a submission file (at most [`MAX_SUBMISSION_BYTES`]).
pub fn read_submission(path: &Path) -> Result<Submission> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::FileNotFound {
            path: path.to_path_buf(),
        },
        _ => Error::Io {
            path: path.to_path_buf(),
            source: e,
        },
    })?;
    if meta.len() > MAX_SUBMISSION_BYTES {
        return Err(Error::Format {
            file: path.display().to_string(),
            detail: format!(
                "{} bytes is more than the {MAX_SUBMISSION_BYTES} a submission may have",
                meta.len()
            ),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    decode_submission(&bytes, &path.display().to_string())
}

/// Writes a submission file.
pub fn write_submission(path: &Path, submission: &Submission) -> Result<()> {
    std::fs::write(path, encode_submission(submission)).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

/// The official validity checks of `rollouts` for `scenario`; `file` and
/// `record` (the rollouts' index in the submission) name the place in
/// errors, which also name the rollout and object.
pub fn validate_rollouts(
    rollouts: &pb::ScenarioRollouts,
    scenario: &LogScene,
    file: &str,
    record: usize,
) -> Result<()> {
    let err = |field: String, detail: String| Error::Schema {
        file: file.to_string(),
        record,
        field,
        detail,
    };
    if rollouts.scenario_id != scenario.scenario_id {
        return Err(err(
            "scenario_id".into(),
            format!(
                "the rollouts are of scenario {:?}, scored against {:?}",
                rollouts.scenario_id, scenario.scenario_id
            ),
        ));
    }
    if rollouts.joint_scenes.len() != ROLLOUTS {
        return Err(err(
            "joint_scenes".into(),
            format!(
                "scenario {}: expected {ROLLOUTS} joint scenes, got {}",
                rollouts.scenario_id,
                rollouts.joint_scenes.len()
            ),
        ));
    }
    let mut want = scenario.sim_agent_ids();
    want.sort_unstable();
    for (r, scene) in rollouts.joint_scenes.iter().enumerate() {
        let mut got: Vec<i64> = scene
            .simulated_trajectories
            .iter()
            .map(|t| i64::from(t.object_id))
            .collect();
        got.sort_unstable();
        if got != want {
            let missing: Vec<i64> = want
                .iter()
                .filter(|i| got.binary_search(i).is_err())
                .copied()
                .collect();
            let extra: Vec<i64> = got
                .iter()
                .filter(|i| want.binary_search(i).is_err())
                .copied()
                .collect();
            let repeated = got.windows(2).find(|w| w[0] == w[1]).map(|w| w[0]);
            return Err(err(
                format!("joint_scenes[{r}]"),
                format!(
                    "scenario {}: the trajectories must be exactly the {} sim agents; missing {missing:?}, not sim agents {extra:?}{}",
                    rollouts.scenario_id,
                    want.len(),
                    repeated.map_or(String::new(), |i| format!(", object {i} twice"))
                ),
            ));
        }
        for (j, t) in scene.simulated_trajectories.iter().enumerate() {
            for (name, v) in [
                ("center_x", &t.center_x),
                ("center_y", &t.center_y),
                ("center_z", &t.center_z),
                ("heading", &t.heading),
            ] {
                let field = || format!("joint_scenes[{r}].simulated_trajectories[{j}].{name}");
                if v.len() != SIM_STEPS {
                    return Err(err(
                        field(),
                        format!(
                            "object {}: expected {SIM_STEPS} steps, got {}",
                            t.object_id,
                            v.len()
                        ),
                    ));
                }
                if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                    return Err(err(
                        field(),
                        format!(
                            "object {}: step {k} is {} (values must be finite)",
                            t.object_id, v[k]
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}
