//! A dataset of scenario shards read on demand: a lazy index of record
//! offsets per shard ([`RecordIndex`], built once and cached), decoding of
//! the scenario asked for, a bounded cache of decoded scenarios and a
//! background thread that decodes the next ones ahead.
//!
//! Memory is bounded by the cache whatever the dataset's size: the indexes
//! hold 16 bytes per record, and at most `cache_scenarios` decoded
//! scenarios (plus the ones being decoded) are kept.

use std::collections::{HashMap, HashSet, VecDeque};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use rayon::prelude::*;

use super::open::{Format, ScenarioReader};
use super::record_index::{IndexLocation, RecordIndex, ShardKind, changed};
use super::source::ScenarioSource;
use super::tfrecord::TfRecordReader;
use super::womd::decode_scenario;
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// Settings of a [`ScenarioDataset`].
#[derive(Clone, Debug)]
pub struct DatasetConfig {
    /// The shards' format; `None` infers it per file from its name.
    pub format: Option<Format>,
    /// Where record indexes are cached.
    pub index: IndexLocation,
    /// Decoded scenarios kept in memory, least recently used dropped first
    /// (at least `prefetch + 1` are kept).
    pub cache_scenarios: usize,
    /// Scenarios decoded ahead, in order, on a background thread after each
    /// [`ScenarioDataset::get`]; 0 starts no thread.
    pub prefetch: usize,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            format: None,
            index: IndexLocation::default(),
            cache_scenarios: 32,
            prefetch: 2,
        }
    }
}

/// The most decoded scenarios a dataset may be asked to cache.
pub const MAX_CACHE_SCENARIOS: usize = 1 << 16;
/// The most scenarios a dataset may be asked to decode ahead.
pub const MAX_PREFETCH: usize = 1 << 10;

enum ShardData {
    Records {
        index: RecordIndex,
        /// Gzip shards only: the stream, positioned after its last read.
        stream: Mutex<Option<TfRecordReader<Box<dyn Read + Send>>>>,
    },
    /// One JSON scenario per file.
    Json { format: Option<Format> },
}

struct Shard {
    path: PathBuf,
    data: ShardData,
}

impl Shard {
    fn records(&self) -> usize {
        match &self.data {
            ShardData::Records { index, .. } => index.records(),
            ShardData::Json { .. } => 1,
        }
    }

    fn file(&self) -> String {
        self.path.display().to_string()
    }

    fn changed(&self, record: usize, what: &str) -> Error {
        changed(&self.path, record, what)
    }

    fn decode(&self, record: usize) -> Result<Scenario> {
        match &self.data {
            ShardData::Json { format } => match ScenarioReader::open(&self.path, *format)?.next() {
                Some(s) => s,
                None => Err(self.changed(record, "no scenario")),
            },
            ShardData::Records { index, stream } => match index.kind {
                ShardKind::TfRecord => index.decode(&self.path, record),
                ShardKind::GzipTfRecord => {
                    let mut guard = stream.lock().unwrap_or_else(|p| p.into_inner());
                    let out = self.decode_streamed(&mut guard, record);
                    if out.is_err() {
                        *guard = None;
                    }
                    out
                }
            },
        }
    }

    /// A gzip shard's record read from its stream, reopened when `record`
    /// lies behind the stream's position.
    fn decode_streamed(
        &self,
        stream: &mut Option<TfRecordReader<Box<dyn Read + Send>>>,
        record: usize,
    ) -> Result<Scenario> {
        if stream.as_ref().is_none_or(|r| r.position() > record) {
            *stream = Some(TfRecordReader::open(&self.path)?);
        }
        let reader = stream.as_mut().expect("opened");
        while reader.position() < record {
            if !reader.skip_record()? {
                return Err(self.changed(record, "the shard ends before it"));
            }
        }
        let mut buf = Vec::new();
        if !reader.read_record(&mut buf)? {
            return Err(self.changed(record, "the shard ends before it"));
        }
        decode_scenario(&buf, &self.file(), record)
    }
}

struct Cache {
    capacity: usize,
    scenarios: HashMap<usize, Arc<Scenario>>,
    /// Least recently used first.
    order: VecDeque<usize>,
    loading: HashSet<usize>,
}

impl Cache {
    fn touch(&mut self, k: usize) -> Option<Arc<Scenario>> {
        let s = self.scenarios.get(&k)?.clone();
        if let Some(p) = self.order.iter().position(|&j| j == k) {
            self.order.remove(p);
        }
        self.order.push_back(k);
        Some(s)
    }

    fn insert(&mut self, k: usize, s: Arc<Scenario>) {
        if self.scenarios.insert(k, s).is_none() {
            self.order.push_back(k);
        }
        while self.order.len() > self.capacity {
            if let Some(old) = self.order.pop_front() {
                self.scenarios.remove(&old);
            }
        }
    }
}

struct Shared {
    shards: Vec<Shard>,
    /// First dataset index of each shard, `[shards + 1]`.
    starts: Vec<usize>,
    cache: Mutex<Cache>,
    ready: Condvar,
}

impl Shared {
    fn cache(&self) -> MutexGuard<'_, Cache> {
        self.cache.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn locate(&self, k: usize) -> (usize, usize) {
        let s = self.starts.partition_point(|&start| start <= k) - 1;
        (s, k - self.starts[s])
    }

    fn decode(&self, k: usize) -> Result<Arc<Scenario>> {
        let (s, record) = self.locate(k);
        self.shards[s].decode(record).map(Arc::new)
    }

    /// Decodes `k` unless it is cached or being decoded; `wait` waits for
    /// another thread's decoding instead of skipping.
    fn fetch(&self, k: usize, wait: bool) -> Option<Result<Arc<Scenario>>> {
        let mut cache = self.cache();
        loop {
            if let Some(s) = cache.touch(k) {
                return Some(Ok(s));
            }
            if !cache.loading.contains(&k) {
                break;
            }
            if !wait {
                return None;
            }
            cache = self.ready.wait(cache).unwrap_or_else(|p| p.into_inner());
        }
        cache.loading.insert(k);
        drop(cache);
        // Cleared however decoding ends (a panic included), so that no
        // waiter waits forever.
        let loading = Loading { shared: self, k };
        let out = self.decode(k);
        if let Ok(s) = &out {
            self.cache().insert(k, s.clone());
        }
        drop(loading);
        Some(out)
    }
}

/// Marks scenario `k` as being decoded; dropping it clears the mark and
/// wakes the threads waiting for `k`.
struct Loading<'a> {
    shared: &'a Shared,
    k: usize,
}

impl Drop for Loading<'_> {
    fn drop(&mut self) {
        self.shared.cache().loading.remove(&self.k);
        self.shared.ready.notify_all();
    }
}

/// Scenarios from shards (WOMD TFRecord, plain or gzip; GPUDrive / Nocturne
/// JSON, one per file), in the order of the paths given and of the records
/// in each, decoded when asked for.
pub struct ScenarioDataset {
    shared: Arc<Shared>,
    prefetch: usize,
    worker: Option<(Sender<Vec<usize>>, JoinHandle<()>)>,
}

impl ScenarioDataset {
    /// Opens the shards at `paths` (in this order): each TFRecord shard's
    /// index is read from its cache file when that still matches the shard,
    /// built from the record headers and cached otherwise. No scenario is
    /// decoded here. A missing file, a file that is not TFRecord or JSON, or
    /// a set holding no scenario is an error.
    pub fn open(paths: &[PathBuf], config: &DatasetConfig) -> Result<Self> {
        if config.cache_scenarios > MAX_CACHE_SCENARIOS {
            return Err(Error::Config(format!(
                "cache_scenarios = {} is over the limit of {MAX_CACHE_SCENARIOS}",
                config.cache_scenarios
            )));
        }
        if config.prefetch > MAX_PREFETCH {
            return Err(Error::Config(format!(
                "prefetch = {} is over the limit of {MAX_PREFETCH}",
                config.prefetch
            )));
        }
        let shards: Vec<Shard> = paths
            .par_iter()
            .map(|p| open_shard(p, config))
            .collect::<Result<_>>()?;
        let mut starts = Vec::with_capacity(shards.len() + 1);
        let mut total = 0usize;
        starts.push(0);
        for s in &shards {
            total += s.records();
            starts.push(total);
        }
        if total == 0 {
            return Err(Error::Config(match paths {
                [] => "a dataset needs at least one file".to_string(),
                [one] => format!("{}: holds no scenario", one.display()),
                _ => format!("the {} files hold no scenario", paths.len()),
            }));
        }
        let shared = Arc::new(Shared {
            shards,
            starts,
            cache: Mutex::new(Cache {
                capacity: config.cache_scenarios.max(config.prefetch + 1),
                scenarios: HashMap::new(),
                order: VecDeque::new(),
                loading: HashSet::new(),
            }),
            ready: Condvar::new(),
        });
        let worker = (config.prefetch > 0).then(|| {
            let (tx, rx) = channel::<Vec<usize>>();
            let shared = shared.clone();
            let handle = std::thread::Builder::new()
                .name("mdgsim-prefetch".into())
                .spawn(move || {
                    while let Ok(ks) = rx.recv() {
                        for k in ks {
                            // Errors are reported to whoever asks for `k`.
                            let _ = shared.fetch(k, false);
                        }
                    }
                })
                .expect("spawn the prefetch thread");
            (tx, handle)
        });
        Ok(Self {
            shared,
            prefetch: config.prefetch,
            worker,
        })
    }

    /// Number of scenarios (a shard whose framing breaks at record `r`
    /// counts `r + 1`: the broken record is reported when reached).
    pub fn len(&self) -> usize {
        *self.shared.starts.last().expect("at least one start")
    }

    /// Whether the dataset is empty (never: opening refuses that).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The file and record index (0-based) of scenario `k`.
    pub fn locate(&self, k: usize) -> Result<(&Path, usize)> {
        self.check(k)?;
        let (s, r) = self.shared.locate(k);
        Ok((&self.shared.shards[s].path, r))
    }

    /// The shards' paths, in order.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.shared.shards.iter().map(|s| s.path.as_path())
    }

    /// Decoded scenarios in memory now.
    pub fn cached(&self) -> usize {
        self.shared.cache().scenarios.len()
    }

    fn check(&self, k: usize) -> Result<()> {
        if k >= self.len() {
            return Err(Error::Config(format!(
                "scenario index {k} out of range for a dataset of {} scenarios",
                self.len()
            )));
        }
        Ok(())
    }

    /// Scenario `k`, from the cache or decoded now; then the next
    /// `prefetch` scenarios are decoded ahead in the background.
    pub fn get(&self, k: usize) -> Result<Arc<Scenario>> {
        self.check(k)?;
        let out = self.shared.fetch(k, true).expect("fetch waits");
        if out.is_ok() && self.prefetch > 0 {
            let ahead: Vec<usize> = (k + 1..(k + 1 + self.prefetch).min(self.len())).collect();
            self.request(ahead);
        }
        out
    }

    fn request(&self, ks: Vec<usize>) {
        if let Some((tx, _)) = &self.worker
            && !ks.is_empty()
        {
            let _ = tx.send(ks);
        }
    }
}

impl Drop for ScenarioDataset {
    fn drop(&mut self) {
        if let Some((tx, handle)) = self.worker.take() {
            drop(tx);
            let _ = handle.join();
        }
    }
}

impl ScenarioSource for ScenarioDataset {
    fn len(&self) -> usize {
        ScenarioDataset::len(self)
    }

    /// Scenario `index`, without [`ScenarioDataset::get`]'s read-ahead: a
    /// consumer of a source says what comes next with
    /// [`ScenarioSource::prefetch`] (a batch draws scenarios at random).
    fn get(&self, index: usize) -> Result<Arc<Scenario>> {
        self.check(index)?;
        self.shared.fetch(index, true).expect("fetch waits")
    }

    fn prefetch(&self, indices: &[usize]) {
        let n = self.len();
        self.request(indices.iter().copied().filter(|&k| k < n).collect());
    }

    fn is_lazy(&self) -> bool {
        true
    }
}

fn open_shard(path: &Path, config: &DatasetConfig) -> Result<Shard> {
    let format = match config.format {
        Some(f) => f,
        None => Format::infer(path)?,
    };
    let data = match format {
        Format::Womd => ShardData::Records {
            index: RecordIndex::open(path, &config.index)?,
            stream: Mutex::new(None),
        },
        Format::GpuDrive | Format::Nocturne => {
            std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
            ShardData::Json {
                format: config.format,
            }
        }
    };
    Ok(Shard {
        path: path.to_path_buf(),
        data,
    })
}
