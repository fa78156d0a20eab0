//! Reading and writing scenario files: WOMD TFRecord, GPUDrive and Nocturne JSON.

pub mod connectivity;
mod dataset;
mod gpudrive;
mod json_path;
mod open;
mod record_index;
mod source;
pub mod tfrecord;
mod womd;
pub mod womd_proto;
mod write;

pub use dataset::{DatasetConfig, MAX_CACHE_SCENARIOS, MAX_PREFETCH, ScenarioDataset};
pub use gpudrive::{
    JSON_CURRENT_TIME_INDEX, JSON_STEP_SECONDS, JsonFlavor, parse_json_scenario,
    parse_json_scenario_sniffed,
};
pub use open::{Format, ScenarioReader, load_scenario};
pub use record_index::{
    IndexLocation, RecordIndex, ShardKind, default_cache_dir, index_paths, is_gzip,
};
pub use source::ScenarioSource;
pub use tfrecord::{TfRecordReader, TfRecordWriter, masked_crc32c};
pub use womd::{
    MPS_PER_MPH, decode_scenario, decode_scenario_at, encode_scenario, from_proto, to_proto,
};
pub use write::write_scenarios;
