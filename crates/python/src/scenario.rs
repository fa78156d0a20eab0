//! The `Scenario` Python class: a read-only view of one loaded scenario.

use std::sync::Arc;

use mdgsim_env::scenario::{MapPoint, Scenario as CoreScenario};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// One signal lane state as Python sees it: (lane_id, state name, stop point (x, y, z)).
type SignalTuple = (i64, &'static str, (f32, f32, f32));

/// Number of per-state features in [`Scenario::trajectories`].
const STATE_FEATURES: usize = 9;

/// One recorded driving scene (tracks, map, signals), re-centred on
/// `origin`. See `mdgsim_env::scenario` for frames and units.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct Scenario {
    pub inner: Arc<CoreScenario>,
}

impl Scenario {
    pub fn new(inner: CoreScenario) -> Self {
        Self {
            inner: Arc::new(inner),
        }
    }
}

fn points_array<'py>(py: Python<'py>, pts: &[MapPoint]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = pts.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    Array2::from_shape_vec((pts.len(), 3), flat)
        .expect("3 values per point")
        .into_pyarray(py)
}

#[pymethods]
impl Scenario {
    /// The source's scenario id.
    #[getter]
    fn scenario_id(&self) -> &str {
        &self.inner.scenario_id
    }

    /// Number of timesteps.
    #[getter]
    fn num_timesteps(&self) -> usize {
        self.inner.num_timesteps()
    }

    /// Index of the current step (10 in WOMD).
    #[getter]
    fn current_time_index(&self) -> usize {
        self.inner.current_time_index
    }

    /// Index of the SDC's track, or None when the source does not say.
    #[getter]
    fn sdc_track_index(&self) -> Option<usize> {
        self.inner.sdc_track_index
    }

    /// Number of tracks.
    #[getter]
    fn num_tracks(&self) -> usize {
        self.inner.tracks.len()
    }

    /// Global position (x, y, z) in metres of the scenario frame's origin.
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = self.inner.origin;
        (o.x, o.y, o.z)
    }

    /// Time of each step (s), float64 array of shape (num_timesteps,).
    #[getter]
    fn timestamps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.timestamps.clone().into_pyarray(py)
    }

    /// Track ids, int64 array of shape (num_tracks,).
    #[getter]
    fn track_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.inner
            .tracks
            .iter()
            .map(|t| t.id)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// Track types ("vehicle", "pedestrian", "cyclist", "other"), one per track.
    #[getter]
    fn track_types(&self) -> Vec<&'static str> {
        self.inner
            .tracks
            .iter()
            .map(|t| t.object_type.as_str())
            .collect()
    }

    /// Tracks to predict as (track_index, difficulty) pairs.
    #[getter]
    fn tracks_to_predict(&self) -> Vec<(usize, u8)> {
        self.inner
            .tracks_to_predict
            .iter()
            .map(|p| (p.track_index, p.difficulty))
            .collect()
    }

    /// Track ids of the objects of interest.
    #[getter]
    fn objects_of_interest(&self) -> Vec<i64> {
        self.inner.objects_of_interest.clone()
    }

    /// All track states as a float32 array of shape (num_tracks, num_timesteps, 9):
    /// x, y, z (m, scenario frame), heading (rad), vx, vy (m/s), length,
    /// width, height (m). Invalid states are all zero; see `valid()`.
    fn trajectories<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f32>> {
        let s = self.inner.clone();
        let (n, t) = (s.tracks.len(), s.num_timesteps());
        let flat = py.detach(move || {
            let mut flat = Vec::with_capacity(n * t * STATE_FEATURES);
            for st in s.tracks.iter().flat_map(|tr| &tr.states) {
                flat.extend_from_slice(&[
                    st.x, st.y, st.z, st.heading, st.vx, st.vy, st.length, st.width, st.height,
                ]);
            }
            flat
        });
        Array3::from_shape_vec((n, t, STATE_FEATURES), flat)
            .expect("one row per state")
            .into_pyarray(py)
    }

    /// Validity mask, bool array of shape (num_tracks, num_timesteps).
    fn valid<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        let s = &self.inner;
        let flat: Vec<bool> = s
            .tracks
            .iter()
            .flat_map(|t| t.states.iter().map(|x| x.valid))
            .collect();
        Array2::from_shape_vec((s.tracks.len(), s.num_timesteps()), flat)
            .expect("one flag per state")
            .into_pyarray(py)
    }

    /// Map features as a list of dicts with keys `id`, `kind` (lane,
    /// road_line, road_edge, crosswalk, speed_bump, driveway, stop_sign),
    /// `type` (the subtype name, or None), and `points` (float32 array of
    /// shape (P, 3), scenario frame, metres; one point for stop signs).
    /// Lanes add `speed_limit_mps`, `entry_lanes`, `exit_lanes`,
    /// `left_neighbors`, `right_neighbors`; stop signs add `controlled_lanes`.
    fn map_features<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let m = &self.inner.map;
        let out = PyList::empty(py);
        let feature = |id: i64,
                       kind: &str,
                       ty: Option<&str>,
                       pts: &[MapPoint]|
         -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            d.set_item("id", id)?;
            d.set_item("kind", kind)?;
            d.set_item("type", ty)?;
            d.set_item("points", points_array(py, pts))?;
            Ok(d)
        };
        for l in &m.lanes {
            let d = feature(l.id, "lane", Some(l.lane_type.as_str()), &l.polyline)?;
            d.set_item("speed_limit_mps", l.speed_limit_mps)?;
            d.set_item("entry_lanes", l.entry_lanes.clone())?;
            d.set_item("exit_lanes", l.exit_lanes.clone())?;
            d.set_item(
                "left_neighbors",
                l.left_neighbors
                    .iter()
                    .map(|n| n.feature_id)
                    .collect::<Vec<_>>(),
            )?;
            d.set_item(
                "right_neighbors",
                l.right_neighbors
                    .iter()
                    .map(|n| n.feature_id)
                    .collect::<Vec<_>>(),
            )?;
            out.append(d)?;
        }
        for l in &m.road_lines {
            out.append(feature(
                l.id,
                "road_line",
                Some(l.line_type.as_str()),
                &l.polyline,
            )?)?;
        }
        for e in &m.road_edges {
            out.append(feature(
                e.id,
                "road_edge",
                Some(e.edge_type.as_str()),
                &e.polyline,
            )?)?;
        }
        for (kind, list) in [
            ("crosswalk", &m.crosswalks),
            ("speed_bump", &m.speed_bumps),
            ("driveway", &m.driveways),
        ] {
            for p in list {
                out.append(feature(p.id, kind, None, &p.polygon)?)?;
            }
        }
        for st in &m.stop_signs {
            let d = feature(st.id, "stop_sign", None, std::slice::from_ref(&st.position))?;
            d.set_item("controlled_lanes", st.controlled_lanes.clone())?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// Signal states per timestep: a list (one entry per step, empty when the
    /// source records none) of lists of (lane_id, state, (x, y, z) stop point).
    fn signal_states(&self) -> Vec<Vec<SignalTuple>> {
        self.inner
            .dynamic_map_states
            .iter()
            .map(|d| {
                d.lane_states
                    .iter()
                    .map(|l| {
                        let p = l.stop_point;
                        (l.lane_id, l.state.as_str(), (p.x, p.y, p.z))
                    })
                    .collect()
            })
            .collect()
    }

    /// The scenario's vital statistics as a dict (what `mdgsim inspect --json` prints).
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner.summary())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// The scenario as a WOMD `Scenario` protobuf (exact: `from_bytes`
    /// gives an equal scenario back); pickling and copying use it.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        let s = self.inner.clone();
        let bytes = py.detach(move || mdgsim_env::io::encode_scenario(&s));
        pyo3::types::PyBytes::new(py, &bytes)
    }

    /// The scenario `to_bytes` encoded: re-centred on `origin` (the
    /// encoded scenario's, for an exact copy) or, without, on its SDC as
    /// when loading a file; `derived_connectivity` marks lane connectivity
    /// as derived from geometry (as JSON sources have it) rather than recorded.
    #[staticmethod]
    #[pyo3(signature = (data, origin=None, derived_connectivity=false))]
    fn from_bytes(
        py: Python<'_>,
        data: &[u8],
        origin: Option<(f64, f64, f64)>,
        derived_connectivity: bool,
    ) -> PyResult<Self> {
        let data = data.to_vec();
        let decoded = py.detach(move || match origin {
            Some((x, y, z)) => mdgsim_env::io::decode_scenario_at(
                &data,
                mdgsim_env::scenario::Origin { x, y, z },
                "<bytes>",
            ),
            None => mdgsim_env::io::decode_scenario(&data, "<bytes>", 0),
        });
        let mut scenario = decoded.map_err(crate::errors::to_py)?;
        if derived_connectivity {
            scenario.map.connectivity =
                mdgsim_env::scenario::ConnectivitySource::DerivedFromGeometry;
        }
        Ok(Self::new(scenario))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let ctor = py.get_type::<Self>().getattr("from_bytes")?;
        let me = slf.borrow();
        let bytes = me.to_bytes(py);
        let derived = me.inner.map.connectivity
            == mdgsim_env::scenario::ConnectivitySource::DerivedFromGeometry;
        (ctor, (bytes, me.origin(), derived))
            .into_pyobject(py)
            .map(|t| t.into_any())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| {
            Arc::ptr_eq(&o.get().inner, &self.inner) || *o.get().inner == *self.inner
        })
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.inner.scenario_id.hash(&mut h);
        self.inner.tracks.len().hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scenario(id={:?}, tracks={}, timesteps={}, map_features={})",
            s.scenario_id,
            s.tracks.len(),
            s.num_timesteps(),
            s.map.num_features()
        )
    }
}
