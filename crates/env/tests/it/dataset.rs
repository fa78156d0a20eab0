//! The lazy scenario dataset: the same scenarios in the same order as eager
//! loading, broken shards reported with file and record when reached, stale
//! indexes rebuilt, and memory bounded by the cache.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mdgsim_env::io::{
    DatasetConfig, IndexLocation, RecordIndex, ShardKind, index_paths, write_scenarios,
};
use mdgsim_env::{Error, Scenario, ScenarioDataset, ScenarioReader};

use crate::common::synthetic;

fn scenes(n: usize, seed: usize) -> Vec<Scenario> {
    (0..n)
        .map(|k| synthetic(seed + k, 3 + k % 4, 20, k % 2 == 0))
        .collect()
}

fn eager(paths: &[PathBuf]) -> Vec<Scenario> {
    paths
        .iter()
        .flat_map(|p| ScenarioReader::open(p, None).unwrap().map(|s| s.unwrap()))
        .collect()
}

fn in_dir(dir: &Path) -> DatasetConfig {
    DatasetConfig {
        index: IndexLocation {
            cache_dir: Some(dir.join("cache")),
        },
        ..Default::default()
    }
}

/// A plain shard of `plain` scenarios and a gzip one of `gzip`, in `dir`.
fn two_shards(dir: &Path, plain: usize, gzip: usize) -> (PathBuf, PathBuf) {
    let (a, b) = (dir.join("a.tfrecord"), dir.join("b.tfrecord.gz"));
    write_scenarios(&a, &scenes(plain, 0), false).unwrap();
    write_scenarios(&b, &scenes(gzip, 100), true).unwrap();
    (a, b)
}

#[test]
fn the_same_scenarios_in_the_same_order_as_eager_loading() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = two_shards(dir.path(), 5, 4);
    let paths = vec![a.clone(), b.clone(), a.clone()];
    let want = eager(&paths);
    // `load_scenario` reads a plain shard's records at their indexed offsets.
    for (k, w) in want[..9].iter().enumerate() {
        let (file, record) = if k < 5 { (&a, k) } else { (&b, k - 5) };
        assert_eq!(
            mdgsim_env::load_scenario(file, None, record).unwrap(),
            *w,
            "record {k}"
        );
    }
    assert!(matches!(
        mdgsim_env::load_scenario(&a, None, 5),
        Err(Error::IndexOutOfRange {
            index: 5,
            available: 5,
            ..
        })
    ));
    for config in [
        DatasetConfig {
            prefetch: 0,
            ..in_dir(dir.path())
        },
        in_dir(dir.path()),
    ] {
        // Opened twice: the second time from the cached indexes.
        for _ in 0..2 {
            let ds = ScenarioDataset::open(&paths, &config).unwrap();
            assert_eq!(ds.len(), want.len());
            for (k, w) in want.iter().enumerate() {
                assert_eq!(*ds.get(k).unwrap(), *w, "scenario {k}");
            }
            // Backwards too (a gzip shard's stream is reopened).
            for k in (0..want.len()).rev() {
                assert_eq!(*ds.get(k).unwrap(), want[k], "scenario {k}");
            }
            assert_eq!(ds.locate(7).unwrap().1, 2);
            assert!(matches!(ds.get(want.len()), Err(Error::Config(_))));
        }
    }
}

#[test]
fn threads_reading_at_once_get_the_same_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = two_shards(dir.path(), 6, 5);
    let paths = vec![a, b];
    let want = eager(&paths);
    let config = DatasetConfig {
        cache_scenarios: 3,
        prefetch: 2,
        ..in_dir(dir.path())
    };
    let ds = ScenarioDataset::open(&paths, &config).unwrap();
    std::thread::scope(|s| {
        for t in 0..4usize {
            let (ds, want) = (&ds, &want);
            s.spawn(move || {
                for round in 0..3 {
                    for j in 0..want.len() {
                        let k = (j * (2 * t + 1) + round) % want.len();
                        assert_eq!(*ds.get(k).unwrap(), want[k], "thread {t}, scenario {k}");
                    }
                }
            });
        }
    });
    assert!(ds.cached() <= 3);
}

/// The byte offset of record `k` in an uncompressed TFRecord file.
fn offset_of(path: &Path, k: usize) -> usize {
    let bytes = std::fs::read(path).unwrap();
    let mut at = 0;
    for _ in 0..k {
        let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        at += 16 + len;
    }
    at
}

/// Reading scenario `k` of `ds` fails with a CRC mismatch of `which`
/// (`"payload CRC"` or `"length CRC"`) naming `file` and the record.
fn assert_corrupt(ds: &ScenarioDataset, k: usize, file: &str, which: &str) {
    match ds.get(k) {
        Err(e @ Error::CorruptRecord { .. }) => {
            let msg = e.to_string();
            let record = format!("record {k}");
            assert!(
                msg.contains(file) && msg.contains(&record) && msg.contains(which),
                "{msg}"
            );
        }
        other => panic!("expected a {which} mismatch at record {k}, got {other:?}"),
    }
}

#[test]
fn a_corrupt_record_is_reported_with_its_file_and_record_when_reached() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shard.tfrecord");
    write_scenarios(&path, &scenes(6, 0), false).unwrap();
    let want = eager(std::slice::from_ref(&path));
    // A flipped payload byte in record 2 and a broken length CRC at record 4.
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[offset_of(&path, 2) + 20] ^= 0x40;
    bytes[offset_of(&path, 4) + 9] ^= 0x01;
    std::fs::write(&path, bytes).unwrap();
    let ds = ScenarioDataset::open(std::slice::from_ref(&path), &in_dir(dir.path())).unwrap();
    // Framing breaks at record 4: records 0-3 and the broken one.
    assert_eq!(ds.len(), 5);
    for k in [0, 1, 3] {
        assert_eq!(*ds.get(k).unwrap(), want[k]);
    }
    let file = path.display().to_string();
    assert_corrupt(&ds, 2, &file, "payload CRC");
    assert_corrupt(&ds, 4, &file, "length CRC");
    // A truncated shard: the same bytes cut short inside record 3.
    let cut = dir.path().join("cut.tfrecord");
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&cut, &bytes[..offset_of(&path, 3) + 30]).unwrap();
    let ds = ScenarioDataset::open(std::slice::from_ref(&cut), &in_dir(dir.path())).unwrap();
    assert_eq!(ds.len(), 4);
    assert!(ds.get(1).is_ok());
    match ds.get(3) {
        Err(e @ Error::Truncated { record: 3, .. }) => {
            assert!(e.to_string().contains("cut.tfrecord"))
        }
        other => panic!("expected a truncated record 3, got {other:?}"),
    }
    // A file that is not TFRecord at all is refused at open.
    let junk = dir.path().join("junk.tfrecord");
    std::fs::write(&junk, b"this is not a tfrecord file at all").unwrap();
    let err = ScenarioDataset::open(&[junk], &in_dir(dir.path()))
        .err()
        .unwrap();
    assert!(err.to_string().contains("junk.tfrecord"), "{err}");
    let missing = ScenarioDataset::open(&[dir.path().join("nope.tfrecord")], &in_dir(dir.path()));
    assert!(matches!(missing, Err(Error::FileNotFound { .. })));
}

#[test]
fn an_index_that_no_longer_matches_its_shard_is_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shard.tfrecord");
    write_scenarios(&path, &scenes(3, 0), false).unwrap();
    // Beside the shard by default (a hidden file the shard globs skip).
    let config = DatasetConfig::default();
    let beside = &index_paths(&path, &config.index)[0];
    assert_eq!(
        ScenarioDataset::open(std::slice::from_ref(&path), &config)
            .unwrap()
            .len(),
        3
    );
    assert!(beside.exists(), "{} was not written", beside.display());
    assert!(
        beside
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with('.')
    );

    // The shard rewritten with more scenarios: the old index is not trusted.
    std::thread::sleep(std::time::Duration::from_millis(20));
    let more = scenes(7, 50);
    write_scenarios(&path, &more, false).unwrap();
    let ds = ScenarioDataset::open(std::slice::from_ref(&path), &config).unwrap();
    assert_eq!(ds.len(), 7);
    assert_eq!(*ds.get(6).unwrap(), more[6]);

    // A damaged index file is rebuilt too.
    let mut bytes = std::fs::read(beside).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0xff;
    std::fs::write(beside, &bytes).unwrap();
    let ds = ScenarioDataset::open(std::slice::from_ref(&path), &config).unwrap();
    assert_eq!(ds.len(), 7);
    assert_eq!(*ds.get(3).unwrap(), more[3]);
    assert_ne!(
        std::fs::read(beside).unwrap(),
        bytes,
        "the damaged index was not rewritten"
    );

    // The rebuilt index describes the shard as it is now.
    let idx = RecordIndex::open(&path, &config.index).unwrap();
    assert_eq!(
        (idx.kind, idx.offsets.len(), idx.broken_at),
        (ShardKind::TfRecord, 7, None)
    );
}

#[cfg(unix)]
#[test]
fn a_read_only_data_directory_gets_no_index_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let path = data.join("shard.tfrecord");
    write_scenarios(&path, &scenes(2, 0), false).unwrap();
    std::fs::set_permissions(&data, std::fs::Permissions::from_mode(0o555)).unwrap();
    // No cache dir given: beside the shard is skipped (the index goes to
    // the user cache directory, or nowhere).
    let location = IndexLocation::default();
    let beside = index_paths(&path, &location)[0].clone();
    let opened = RecordIndex::open(&path, &location).map(|i| i.records());
    std::fs::set_permissions(&data, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(opened.unwrap(), 2);
    assert!(
        !beside.exists(),
        "an index was written into a read-only directory"
    );
}

#[test]
fn memory_stays_bounded_by_the_cache_over_ten_thousand_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    // 10,000 small scenarios in 4 shards.
    let base = scenes(8, 0);
    let mut paths = Vec::new();
    for s in 0..4 {
        let p = dir.path().join(format!("train.tfrecord-{s:05}-of-00004"));
        write_scenarios(&p, (0..2500).map(|k| &base[(k + s) % base.len()]), false).unwrap();
        paths.push(p);
    }
    let config = DatasetConfig {
        cache_scenarios: 16,
        prefetch: 4,
        ..in_dir(dir.path())
    };
    let ds = ScenarioDataset::open(&paths, &config).unwrap();
    assert_eq!(ds.len(), 10_000);
    let mut held: Option<Arc<Scenario>> = None;
    for k in 0..ds.len() {
        let s = ds.get(k).unwrap();
        if k % 997 == 0 {
            let (file, record) = ds.locate(k).unwrap();
            let s_eager = mdgsim_env::load_scenario(file, None, record).unwrap();
            assert_eq!(*s, s_eager, "scenario {k}");
        }
        assert!(ds.cached() <= 16, "{} scenarios cached at {k}", ds.cached());
        held = Some(s);
    }
    // Only the cache and the caller hold decoded scenarios.
    assert!(Arc::strong_count(held.as_ref().unwrap()) <= 2);
    // Reopening reads the indexes only.
    let t0 = std::time::Instant::now();
    let again = ScenarioDataset::open(&paths, &config).unwrap();
    assert_eq!(again.len(), 10_000);
    assert_eq!(again.cached(), 0);
    eprintln!("reopened 10,000 scenarios in {:?}", t0.elapsed());
}
