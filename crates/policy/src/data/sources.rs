//! Where scenes come from, for training and evaluation:
//!
//! - [`BuiltinScenes`]: the built-in scenario families; each (family,
//!   seed) is generated, replayed to its current time index and turned into
//!   scene tensors, so any batch is a pure function of the seeds it names;
//! - [`FileScenes`]: scenario files (WOMD TFRecord, GPUDrive / Nocturne
//!   JSON) streamed one scenario at a time, in order, cycling when the last
//!   file ends; each scenario is taken at its current time index.
//!
//! [`SceneSource`] is either, addressed by a running scene index so that a
//! resumed training run sees the same scenes as an uninterrupted one.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, check_density, generate_with_density};
use mdgsim_env::sim::{SimConfig, Simulator};
use mdgsim_env::{Scenario, ScenarioReader};

use crate::config::MdgConfig;
use crate::data::scene::{SceneBuilder, SceneTensors};
use crate::error::{Error, Result};

/// Scene `k` of a built-in set: family `families[k % len]`, seed
/// `first_seed + k / len`.
#[derive(Clone, Debug)]
pub struct BuiltinScenes {
    /// Families cycled through.
    pub families: Vec<Family>,
    /// Seed of scene 0.
    pub first_seed: u64,
    /// Traffic densities (multipliers of every arrival rate) cycled over
    /// the seeds: scene `k` has `densities[(k / families) % len]`.
    pub densities: Vec<f32>,
}

impl Default for BuiltinScenes {
    fn default() -> Self {
        Self {
            families: Family::ALL.to_vec(),
            first_seed: 0,
            densities: vec![1.0],
        }
    }
}

/// The replay simulator of `s` at its current step and the scene tensors there.
pub fn scene_of(s: Arc<Scenario>, config: &MdgConfig) -> Result<(Simulator, SceneTensors)> {
    let sim = Simulator::new(s.clone(), SimConfig::replay())?;
    let tensors = SceneBuilder::new(&s, config).build(&sim.view(&[]));
    Ok((sim, tensors))
}

impl BuiltinScenes {
    /// The family and seed of scene `k`.
    pub fn family_seed(&self, k: u64) -> (Family, u64) {
        let len = self.families.len().max(1) as u64;
        (self.families[(k % len) as usize], self.first_seed + k / len)
    }

    /// The traffic density of scene `k`.
    pub fn density(&self, k: u64) -> f32 {
        let (f, d) = (
            self.families.len().max(1) as u64,
            self.densities.len().max(1) as u64,
        );
        self.densities
            .get(((k / f) % d) as usize)
            .copied()
            .unwrap_or(1.0)
    }

    /// The scenario of scene `k`.
    pub fn scenario(&self, k: u64) -> Result<Arc<Scenario>> {
        if self.families.is_empty() {
            return Err(Error::Config("no built-in families given".into()));
        }
        for &d in &self.densities {
            check_density(d)?;
        }
        let (f, seed) = self.family_seed(k);
        Ok(Arc::new(generate_with_density(f, seed, self.density(k))))
    }

    /// The tensors of scene `k` for `config`.
    pub fn scene(&self, k: u64, config: &MdgConfig) -> Result<SceneTensors> {
        Ok(scene_of(self.scenario(k)?, config)?.1)
    }

    /// Scenes `from .. from + count`.
    pub fn batch(&self, from: u64, count: usize, config: &MdgConfig) -> Result<Vec<SceneTensors>> {
        (from..from + count as u64)
            .map(|k| self.scene(k, config))
            .collect()
    }
}

/// Scenario files read in order, one scenario in memory at a time.
pub struct FileScenes {
    paths: Vec<PathBuf>,
    file: usize,
    reader: Option<ScenarioReader>,
    /// Index of the next scene (counting across files and cycles).
    next: u64,
    seen_this_pass: u64,
}

impl std::fmt::Debug for FileScenes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileScenes")
            .field("paths", &self.paths)
            .field("next", &self.next)
            .finish()
    }
}

impl FileScenes {
    /// A stream over `paths` (format inferred from each name). Every path
    /// must exist.
    pub fn new(paths: Vec<PathBuf>) -> Result<Self> {
        if paths.is_empty() {
            return Err(Error::Config("no scenario files given".into()));
        }
        for p in &paths {
            std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        }
        Ok(Self {
            paths,
            file: 0,
            reader: None,
            next: 0,
            seen_this_pass: 0,
        })
    }

    /// Index of the next scene.
    pub fn position(&self) -> u64 {
        self.next
    }

    /// Advances to the next scenario (opening the next file, or starting the
    /// next pass, as needed); `decode` false skips it without decoding.
    fn advance(&mut self, decode: bool) -> Result<Option<Scenario>> {
        let mut empty_files = 0;
        loop {
            if self.reader.is_none() {
                self.reader = Some(ScenarioReader::open(&self.paths[self.file], None)?);
            }
            let reader = self.reader.as_mut().expect("opened above");
            let got = if decode {
                reader.next().transpose()?.map(Some)
            } else {
                reader.skip_one()?.then_some(None)
            };
            if let Some(s) = got {
                self.next += 1;
                self.seen_this_pass += 1;
                return Ok(s);
            }
            // This file is done: the next one, or the next pass.
            self.reader = None;
            self.file += 1;
            empty_files += 1;
            if self.file == self.paths.len() {
                self.file = 0;
                if self.seen_this_pass == 0 {
                    return Err(Error::Config(format!(
                        "the scenario files hold no scenario: {:?}",
                        self.paths
                    )));
                }
                self.seen_this_pass = 0;
            }
            if empty_files > 2 * self.paths.len() {
                return Err(Error::Config("the scenario files hold no scenario".into()));
            }
        }
    }

    /// The next scenario.
    pub fn next_scenario(&mut self) -> Result<Scenario> {
        Ok(self.advance(true)?.expect("decoded"))
    }

    /// Skips `n` scenes without decoding them.
    pub fn skip(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.advance(false)?;
        }
        Ok(())
    }
}

/// Scenes for training or evaluation.
#[derive(Debug)]
pub enum SceneSource {
    /// Built-in families.
    Builtin(BuiltinScenes),
    /// Scenario files, streamed.
    Files(FileScenes),
}

impl SceneSource {
    /// Built-in scenes of the named `families` (all of them when empty) from
    /// `first_seed`, cycling `densities` over the seeds (1 when empty).
    pub fn builtin(families: &[String], first_seed: u64, densities: Vec<f32>) -> Result<Self> {
        let families = if families.is_empty() {
            Family::ALL.to_vec()
        } else {
            families
                .iter()
                .map(|f| Family::from_name(f))
                .collect::<std::result::Result<_, _>>()?
        };
        Ok(Self::Builtin(BuiltinScenes {
            families,
            first_seed,
            densities: if densities.is_empty() {
                vec![1.0]
            } else {
                densities
            },
        }))
    }

    /// Names of the kinds of source [`SceneSource::from_spec`] takes.
    pub const KINDS: [&'static str; 2] = ["builtin", "files"];

    /// A source by kind: `"builtin"` (the named `families`, from
    /// `first_seed`, cycling `densities`, each checked) or `"files"` (the
    /// scenario files at `paths`, streamed in order).
    pub fn from_spec(
        kind: &str,
        families: &[String],
        first_seed: u64,
        paths: Vec<std::path::PathBuf>,
        densities: Vec<f32>,
    ) -> Result<Self> {
        match kind {
            "builtin" => Self::builtin(families, first_seed, densities),
            "files" => Ok(Self::Files(FileScenes::new(paths)?)),
            other => Err(mdgsim_env::names::unknown("data kind", other, &Self::KINDS).into()),
        }
    }

    /// The scenario of scene `k`. Files are read in order: `k` must not be
    /// behind the stream's position (scenes skipped to reach it are not decoded).
    pub fn scenario(&mut self, k: u64) -> Result<Arc<Scenario>> {
        match self {
            Self::Builtin(b) => b.scenario(k),
            Self::Files(f) => {
                if k < f.position() {
                    return Err(Error::Config(format!(
                        "scene {k} requested after scene {} of a file stream",
                        f.position()
                    )));
                }
                f.skip(k - f.position())?;
                Ok(Arc::new(f.next_scenario()?))
            }
        }
    }

    /// Scenes `from .. from + count` as tensors for `config`.
    pub fn batch(
        &mut self,
        from: u64,
        count: usize,
        config: &MdgConfig,
    ) -> Result<Vec<SceneTensors>> {
        (from..from + count as u64)
            .map(|k| Ok(scene_of(self.scenario(k)?, config)?.1))
            .collect()
    }
}
