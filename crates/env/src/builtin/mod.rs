//! Built-in procedural scenarios: the default that needs no download, and
//! the training set of the MDG policy.
//!
//! Each family builds a full [`Scenario`] (lane graph with connectivity and
//! speed limits, road edges enclosing the drivable area, road lines,
//! crosswalks, signal phases) and records its 91-step "log" from a
//! simulation of varied traffic (see [`recorder`]). The result depends only
//! on `(family, seed)`.

mod arterial;
mod highway;
mod intersection;
mod map_builder;
pub mod recorder;
mod roundabout;
mod shapes;
mod tiling;
mod tjunction;

pub use tiling::tiled;

use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// A family of built-in scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Signalised four-way intersection with turn lanes and crosswalks.
    Intersection,
    /// Stop-controlled T-junction.
    TJunction,
    /// Three-lane highway with an on-ramp merge.
    Highway,
    /// Curved two-way arterial, two lanes each way, parked cars along the
    /// curbs, a signalised mid-block crosswalk, cyclists, lane changes;
    /// its layout (widths, speed limit, bends) varies with the seed.
    Arterial,
    /// Single-lane four-arm roundabout with give-way entries; its layout
    /// (radius, widths, arm angles) varies with the seed.
    Roundabout,
}

impl Family {
    /// All families.
    pub const ALL: [Family; 5] = [
        Family::Intersection,
        Family::TJunction,
        Family::Highway,
        Family::Arterial,
        Family::Roundabout,
    ];

    /// Name: `intersection`, `t_junction`, `highway`, `arterial`, `roundabout`.
    pub fn name(self) -> &'static str {
        match self {
            Family::Intersection => "intersection",
            Family::TJunction => "t_junction",
            Family::Highway => "highway",
            Family::Arterial => "arterial",
            Family::Roundabout => "roundabout",
        }
    }

    /// Parses [`Family::name`]'s names.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                crate::names::unknown("built-in family", name, &Self::ALL.map(Family::name))
            })
    }
}

/// The busiest traffic density a built-in scene may be generated at (times
/// the family's arrival rates).
pub const MAX_DENSITY: f32 = 16.0;

/// Checks a traffic density: finite, in `(0, MAX_DENSITY]`.
pub fn check_density(density: f32) -> Result<f32> {
    if density.is_finite() && density > 0.0 && density <= MAX_DENSITY {
        Ok(density)
    } else {
        Err(Error::Config(format!(
            "density must be in (0, {MAX_DENSITY}], got {density}"
        )))
    }
}

/// The generator of a family's layout for `seed`.
fn layout_rng(family: Family, seed: u64) -> crate::rng::Rng {
    crate::rng::Rng::new(seed, 0x6c61_796f_7574 + family as u64)
}

/// Generates the scenario of `family` for `seed`.
pub fn generate(family: Family, seed: u64) -> Scenario {
    generate_with_density(family, seed, 1.0)
}

/// Like [`generate`] with every arrival rate multiplied by `density`
/// (busier scenes for benchmarks and stress tests; see [`check_density`]).
pub fn generate_with_density(family: Family, seed: u64, density: f32) -> Scenario {
    let mut spec = match family {
        Family::Intersection => intersection::spec(),
        Family::TJunction => tjunction::spec(),
        Family::Highway => highway::spec(),
        // The layouts have a stream of their own, so that the traffic's
        // draws are the same whatever the layout drew.
        Family::Arterial => arterial::spec(&mut layout_rng(family, seed)),
        Family::Roundabout => roundabout::spec(&mut layout_rng(family, seed)),
    };
    for e in &mut spec.entries {
        e.rate *= density;
    }
    let mut rng = crate::rng::Rng::new(seed, family as u64 + 1);
    recorder::record(spec, &mut rng, format!("{}-{seed:06}", family.name()))
}
