//! Model and training settings, with the paper's preset and one sized for a
//! 2-core CPU.

/// MDG settings. Shapes: actions `[N, T_a, 2]` with `T_a = horizon / chunk`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MdgConfig {
    /// Model width D.
    pub dim: usize,
    /// Query-centric Transformer layers of the scene encoder.
    pub encoder_layers: usize,
    /// MLP-Mixer layers per input modality.
    pub mixer_layers: usize,
    /// Denoiser blocks ...
    pub denoiser_blocks: usize,
    /// ... of this many layers each.
    pub layers_per_block: usize,
    /// Attention heads.
    pub heads: usize,
    /// Feed-forward width.
    pub feed_forward: usize,
    /// Dropout probability in training.
    pub dropout: f32,
    /// Agents per scene in training (N).
    pub agents: usize,
    /// Map polylines per scene (N_m) ...
    pub polylines: usize,
    /// ... of this many waypoints (N_w).
    pub waypoints: usize,
    /// Traffic lights per scene (N_s).
    pub signals: usize,
    /// Pieces of the ego's route (planning), each of `waypoints` points
    /// along the SDC's route ahead; only the ego attends to them. 0 (the
    /// presets' value) leaves them out, as for behaviour simulation.
    #[serde(default)]
    pub route_pieces: usize,
    /// Whose surroundings the `N_m` map pieces cover: every agent row's
    /// (the presets'; query-centric as in the paper) or only the SDC's
    /// (checkpoints written before this setting existed).
    #[serde(default)]
    pub map_around: MapAround,
    /// History steps including the current one (H).
    pub history: usize,
    /// Future steps of 0.1 s (T).
    pub horizon: usize,
    /// Simulator steps per action step.
    pub chunk: usize,
    /// Highest noise level (K); level 0 is clean.
    pub levels: usize,
    /// Modes of the auxiliary predictor (M).
    pub modes: usize,
    /// The action space: (acceleration, yaw rate) or (acceleration,
    /// curvature); checkpoints written before this setting are unicycle.
    #[serde(default)]
    pub actions: ActionSpace,
    /// Mean of the (acceleration, yaw rate or curvature) actions, for
    /// normalisation.
    pub action_mean: [f32; 2],
    /// Standard deviation of the actions, for normalisation.
    pub action_std: [f32; 2],
    /// Weight of the auxiliary prediction loss (lambda).
    pub prediction_weight: f32,
    /// AdamW learning rate.
    pub learning_rate: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Linear warm-up steps.
    pub warmup_steps: usize,
    /// The learning rate is multiplied by `lr_decay` every `lr_decay_every` steps.
    pub lr_decay: f64,
    /// See `lr_decay`.
    pub lr_decay_every: usize,
    /// Gradient-norm clip.
    pub grad_clip: f64,
}

/// The two action components after the acceleration (m/s^2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSpace {
    /// Yaw rate (rad/s): the simulator's unicycle; turns an agent at rest.
    #[default]
    Unicycle,
    /// Curvature (1/m): the simulator's curvature model, yaw rate = speed x
    /// curvature with the curvature bounded by the agent's length.
    Curvature,
}

impl ActionSpace {
    /// The simulator's dynamics model of these actions (default bounds).
    pub fn dynamics(self) -> mdgsim_env::dynamics::DynamicsModel {
        use mdgsim_env::dynamics::DynamicsModel;
        match self {
            ActionSpace::Unicycle => DynamicsModel::Unicycle(Default::default()),
            ActionSpace::Curvature => DynamicsModel::Curvature(Default::default()),
        }
    }
}

/// How the map pieces of a scene are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapAround {
    /// The pieces nearest the SDC (the first checkpoints' choice: agents far
    /// from the SDC see little map).
    #[default]
    Sdc,
    /// Round robin over the agent rows: each row's nearest piece first,
    /// then each row's second nearest, ... (the union of every agent's
    /// nearest pieces), so that every agent sees its own lane.
    Agents,
}

impl MdgConfig {
    /// A preset by name: `"cpu-small"` (or `"cpu_small"`) or `"paper"`.
    pub fn preset(name: &str) -> crate::Result<Self> {
        match name {
            "cpu-small" | "cpu_small" => Ok(Self::cpu_small()),
            "paper" => Ok(Self::paper()),
            other => Err(crate::Error::Config(format!(
                "unknown preset {other:?}: expected \"cpu-small\" or \"paper\""
            ))),
        }
    }

    /// These settings with `overrides`, a JSON object of settings (for
    /// example `{"learning_rate": 1e-3}`), applied; a key that is not a
    /// setting is refused. The result is validated.
    pub fn with_overrides(&self, overrides: &str) -> crate::Result<Self> {
        let bad = |m: String| crate::Error::Config(format!("config overrides: {m}"));
        let mut value = serde_json::to_value(self).map_err(|e| bad(e.to_string()))?;
        let over: serde_json::Value =
            serde_json::from_str(overrides).map_err(|e| bad(e.to_string()))?;
        let obj = value
            .as_object_mut()
            .expect("a struct serialises to an object");
        let Some(over) = over.as_object() else {
            return Err(crate::Error::Config(
                "config overrides must be a JSON object".into(),
            ));
        };
        for (k, v) in over {
            if !obj.contains_key(k) {
                return Err(crate::Error::Config(format!(
                    "unknown config setting {k:?}"
                )));
            }
            obj.insert(k.clone(), v.clone());
        }
        let config: Self = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The paper's size: D = 256, 6 encoder layers, 2 blocks of 3 denoiser
    /// layers, 8 heads, about 10 M parameters.
    pub fn paper() -> Self {
        Self {
            dim: 256,
            encoder_layers: 6,
            mixer_layers: 2,
            denoiser_blocks: 2,
            layers_per_block: 3,
            heads: 8,
            feed_forward: 1024,
            dropout: 0.1,
            agents: 64,
            polylines: 320,
            waypoints: 16,
            signals: 16,
            route_pieces: 0,
            map_around: MapAround::Agents,
            history: 11,
            horizon: 80,
            chunk: 2,
            levels: 5,
            modes: 6,
            actions: ActionSpace::Unicycle,
            action_mean: [0.0, 0.0],
            action_std: [1.0, 0.5],
            prediction_weight: 5.0,
            learning_rate: 2e-4,
            weight_decay: 0.01,
            warmup_steps: 1000,
            lr_decay: 0.98,
            lr_decay_every: 2000,
            grad_clip: 1.0,
        }
    }

    /// A preset for training on a 2-core CPU within an hour: D = 64, fewer
    /// layers, heads, agents and polylines; the method's constants
    /// unchanged. One block of two denoiser layers, two heads and 64 map
    /// pieces keep a one-step sample of 64 agents under 100 ms on a 2-core
    /// machine (a denoiser layer costs about 20 ms there, mostly in the
    /// `exp` of the agent-to-map attention weights).
    pub fn cpu_small() -> Self {
        Self {
            dim: 64,
            encoder_layers: 2,
            mixer_layers: 1,
            denoiser_blocks: 1,
            layers_per_block: 2,
            heads: 2,
            feed_forward: 128,
            dropout: 0.0,
            agents: 32,
            polylines: 64,
            waypoints: 8,
            signals: 8,
            warmup_steps: 200,
            lr_decay_every: 500,
            learning_rate: 5e-4,
            ..Self::paper()
        }
    }

    /// Action steps `T_a = horizon / chunk`.
    pub fn action_steps(&self) -> usize {
        self.horizon / self.chunk
    }

    /// The physical action (m/s^2, then rad/s or 1/m) of a normalised one.
    pub fn physical_action(&self, a: [f32; 2]) -> [f32; 2] {
        [
            a[0] * self.action_std[0] + self.action_mean[0],
            a[1] * self.action_std[1] + self.action_mean[1],
        ]
    }

    /// The normalised action of a physical one (m/s^2, then rad/s or 1/m).
    pub fn normalised_action(&self, a: [f32; 2]) -> [f32; 2] {
        [
            (a[0] - self.action_mean[0]) / self.action_std[0],
            (a[1] - self.action_mean[1]) / self.action_std[1],
        ]
    }

    /// Whether `other` describes the same model: every setting equal except
    /// the optimiser's (learning rate and its schedule, weight decay,
    /// gradient clipping), which a resumed run may change (to anneal the
    /// learning rate, say).
    pub fn same_model(&self, other: &Self) -> bool {
        let optimiser_free = |c: &Self| Self {
            learning_rate: 0.0,
            weight_decay: 0.0,
            warmup_steps: 0,
            lr_decay: 0.0,
            lr_decay_every: 0,
            grad_clip: 0.0,
            ..c.clone()
        };
        optimiser_free(self) == optimiser_free(other)
    }

    /// Checks that the settings fit together.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::Error::Config(m));
        for (name, v, lo, hi) in [
            ("dim", self.dim, 1, limits::DIM),
            ("encoder_layers", self.encoder_layers, 0, limits::LAYERS),
            ("mixer_layers", self.mixer_layers, 0, limits::LAYERS),
            ("denoiser_blocks", self.denoiser_blocks, 1, limits::LAYERS),
            ("layers_per_block", self.layers_per_block, 1, limits::LAYERS),
            ("heads", self.heads, 1, limits::HEADS),
            ("feed_forward", self.feed_forward, 1, limits::FEED_FORWARD),
            ("agents", self.agents, 1, limits::AGENTS),
            ("polylines", self.polylines, 1, limits::POLYLINES),
            ("waypoints", self.waypoints, 2, limits::WAYPOINTS),
            ("signals", self.signals, 0, limits::SIGNALS),
            ("route_pieces", self.route_pieces, 0, limits::POLYLINES),
            ("history", self.history, 1, limits::HISTORY),
            ("horizon", self.horizon, 1, limits::HORIZON),
            ("levels", self.levels, 1, limits::LEVELS),
            ("modes", self.modes, 1, limits::MODES),
        ] {
            if v < lo || v > hi {
                return bad(format!("{name} must be between {lo} and {hi}, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad(format!("dropout {} must be in [0, 1)", self.dropout));
        }
        let finite = self.action_mean.iter().all(|m| m.is_finite())
            && self.prediction_weight.is_finite()
            && self.learning_rate.is_finite()
            && self.learning_rate >= 0.0
            && self.weight_decay.is_finite()
            && self.lr_decay.is_finite()
            && self.grad_clip.is_finite();
        if !finite {
            return bad(
                "action_mean, prediction_weight, learning_rate, weight_decay, lr_decay and grad_clip must be finite"
                    .into(),
            );
        }
        if self.chunk == 0 || !self.horizon.is_multiple_of(self.chunk) {
            return bad(format!(
                "horizon {} must be a positive multiple of chunk {}",
                self.horizon, self.chunk
            ));
        }
        if self.heads == 0 || !self.dim.is_multiple_of(self.heads) {
            return bad(format!(
                "dim {} must be a multiple of heads {}",
                self.dim, self.heads
            ));
        }
        if self.levels == 0 {
            return bad("levels (K) must be at least 1".into());
        }
        if self.action_std.iter().any(|s| !s.is_finite() || *s <= 0.0) {
            return bad(format!("action_std {:?} must be positive", self.action_std));
        }
        Ok(())
    }
}

impl Default for MdgConfig {
    fn default() -> Self {
        Self::cpu_small()
    }
}

/// Upper bounds on a config's sizes, checked by [`MdgConfig::validate`]
/// before a model of that size is built (a checkpoint's metadata is a
/// config too).
pub mod limits {
    /// Model width.
    pub const DIM: usize = 4096;
    /// Layers of any one kind.
    pub const LAYERS: usize = 64;
    /// Attention heads.
    pub const HEADS: usize = 64;
    /// Feed-forward width.
    pub const FEED_FORWARD: usize = 16_384;
    /// Agents per scene.
    pub const AGENTS: usize = 1024;
    /// Map pieces (and route pieces) per scene.
    pub const POLYLINES: usize = 4096;
    /// Points per map piece.
    pub const WAYPOINTS: usize = 256;
    /// Traffic-light tokens.
    pub const SIGNALS: usize = 256;
    /// History steps.
    pub const HISTORY: usize = 100;
    /// Future steps (100 s at 0.1 s).
    pub const HORIZON: usize = 1000;
    /// Noise levels.
    pub const LEVELS: usize = 100;
    /// Predictor modes.
    pub const MODES: usize = 64;
    /// Samples per call of the sampler.
    pub const SAMPLES: usize = 1024;
    /// Denoising steps of a schedule.
    pub const SCHEDULE_STEPS: usize = 1000;
}
