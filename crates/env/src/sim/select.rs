//! Resolving [`Selector`]s to track indices.

use super::selector::Selector;
use crate::error::{Error, Result};
use crate::scenario::{ObjectType, Scenario};

/// Track indices selected by the union of `selectors`, sorted by distance to
/// the SDC at the current step (the SDC first, then by index on ties), at
/// most `max` of them. An error names the selector that matched nothing or
/// the id that does not exist.
pub fn select_agents(
    s: &Scenario,
    selectors: &[Selector],
    max: Option<usize>,
) -> Result<Vec<usize>> {
    let t = s.current_time_index;
    let valid_now = |i: usize| s.tracks[i].states[t].valid;
    let sdc_xy = s
        .sdc()
        .map(|tr| tr.states[t])
        .filter(|st| st.valid)
        .map(|st| (st.x, st.y));
    let err = |sel: &Selector, detail: String| Error::Selection {
        selector: sel.describe(),
        detail,
    };
    let mut chosen: Vec<usize> = Vec::new();
    for sel in selectors {
        let found: Vec<usize> = match sel {
            Selector::Sdc => s.sdc_track_index.into_iter().collect(),
            Selector::TracksToPredict => {
                s.tracks_to_predict.iter().map(|p| p.track_index).collect()
            }
            Selector::ObjectsOfInterest => s
                .objects_of_interest
                .iter()
                .filter_map(|&id| s.track_index(id))
                .collect(),
            Selector::AllValid => (0..s.tracks.len()).filter(|&i| valid_now(i)).collect(),
            Selector::Vehicles => (0..s.tracks.len())
                .filter(|&i| valid_now(i) && s.tracks[i].object_type == ObjectType::Vehicle)
                .collect(),
            Selector::TrackIds(ids) => {
                let mut v = Vec::new();
                for &id in ids {
                    v.push(
                        s.track_index(id)
                            .ok_or_else(|| err(sel, format!("no track has id {id}")))?,
                    );
                }
                v
            }
            Selector::WithinRadiusOfSdc(r) => {
                let (x, y) = sdc_xy.ok_or_else(|| {
                    err(
                        sel,
                        "the SDC is unknown or invalid at the current step".into(),
                    )
                })?;
                (0..s.tracks.len())
                    .filter(|&i| {
                        let st = &s.tracks[i].states[t];
                        valid_now(i) && (st.x - x).hypot(st.y - y) <= *r
                    })
                    .collect()
            }
        };
        if found.is_empty() {
            return Err(err(
                sel,
                format!("matches no track in scenario {}", s.scenario_id),
            ));
        }
        chosen.extend(found);
    }
    chosen.sort_unstable();
    chosen.dedup();
    let dist = |i: usize| {
        let st = &s.tracks[i].states[t];
        match (sdc_xy, st.valid) {
            (Some((x, y)), true) => (st.x - x).hypot(st.y - y),
            _ => f32::INFINITY,
        }
    };
    chosen.sort_by(|&a, &b| {
        let sdc_first = (Some(b) == s.sdc_track_index).cmp(&(Some(a) == s.sdc_track_index));
        sdc_first.then(dist(a).total_cmp(&dist(b))).then(a.cmp(&b))
    });
    if let Some(m) = max {
        chosen.truncate(m);
    }
    Ok(chosen)
}
