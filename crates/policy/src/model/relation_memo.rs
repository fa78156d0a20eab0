//! A memo of the relation encoding for inference. The Fourier embedding
//! of a relative pose `(dx, dy, dheading)` is a pure function of the pose's
//! bits (the weights fixed), and a scene's static tokens (map pieces,
//! traffic lights) keep their relative poses from one replan to the next
//! and between the groups of one scene: about half of a closed-loop
//! scene's pairs. A model with constant weights (loaded for inference)
//! looks those up instead of recomputing them; the values are the same
//! bits as computed (rows of a product do not depend on the other rows).

use std::collections::HashMap;
use std::sync::Mutex;

/// Bytes of embeddings a memo holds at most; when an insertion would pass
/// it, the memo starts again empty (32 MiB: 131,072 poses at D = 64).
pub const MEMO_BYTES: usize = 32 << 20;

/// The bits of one relative pose, the memo's key.
pub type PoseBits = [u32; 3];

/// Embeddings of relative poses by their bits, `D` values each; shared by
/// the threads that encode scenes (one lock per lookup and per insertion).
#[derive(Debug, Default)]
pub struct RelationMemo {
    entries: Mutex<Entries>,
}

#[derive(Debug, Default)]
struct Entries {
    /// Pose bits to the entry's index into `values`.
    index: HashMap<PoseBits, usize>,
    /// `[entries, D]`.
    values: Vec<f32>,
}

/// What a lookup leaves to compute: the rows holding the first occurrence
/// of each pose the memo lacks (every row not to be memoised too), and for
/// every row not filled, the index into those of the pose it holds.
#[derive(Debug, Default)]
pub struct Missing {
    /// Rows to compute: one per distinct missing pose to memoise, then...
    pub rows: Vec<usize>,
    /// ... whether each is to be memoised once computed.
    pub memoise: Vec<bool>,
    /// `(row, k)`: row `row` takes the `k`-th computed embedding.
    pub fills: Vec<(usize, usize)>,
}

impl RelationMemo {
    /// Writes the memoised embedding of each pose of `keys` whose row
    /// `memoise` accepts into its row of `out` (`[keys.len(), d]`) and
    /// returns the rest.
    pub fn fill(
        &self,
        keys: &[PoseBits],
        memoise: &dyn Fn(usize) -> bool,
        d: usize,
        out: &mut [f32],
    ) -> Missing {
        let entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        let mut pending: HashMap<PoseBits, usize> = HashMap::new();
        let mut missing = Missing::default();
        for (row, key) in keys.iter().enumerate() {
            if !memoise(row) {
                missing.rows.push(row);
                missing.memoise.push(false);
                missing.fills.push((row, missing.rows.len() - 1));
                continue;
            }
            if let Some(&e) = entries.index.get(key) {
                out[row * d..(row + 1) * d].copy_from_slice(&entries.values[e * d..(e + 1) * d]);
                continue;
            }
            let k = *pending.entry(*key).or_insert_with(|| {
                missing.rows.push(row);
                missing.memoise.push(true);
                missing.rows.len() - 1
            });
            missing.fills.push((row, k));
        }
        missing
    }

    /// Memoises the embeddings `values` (`[keys.len(), d]`) of the poses
    /// `keys` that `memoise` marks; starts again empty first when they
    /// would pass [`MEMO_BYTES`].
    pub fn insert(&self, keys: &[PoseBits], memoise: &[bool], d: usize, values: &[f32]) {
        let mut entries = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        let capacity = MEMO_BYTES / (4 * d.max(1));
        let count = memoise.iter().filter(|&&m| m).count();
        if entries.index.len() + count > capacity {
            entries.index.clear();
            entries.values.clear();
        }
        for (k, key) in keys.iter().enumerate() {
            let next = entries.index.len();
            if !memoise[k] || next >= capacity {
                continue;
            }
            if let std::collections::hash_map::Entry::Vacant(slot) = entries.index.entry(*key) {
                slot.insert(next);
                entries
                    .values
                    .extend_from_slice(&values[k * d..(k + 1) * d]);
            }
        }
    }

    /// Poses memoised.
    pub fn len(&self) -> usize {
        self.entries
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .index
            .len()
    }

    /// Whether no pose is memoised.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_what_it_holds_computes_each_missing_pose_once_and_starts_again_when_full() {
        let memo = RelationMemo::default();
        let d = 2;
        let keys = [[1, 2, 3], [4, 5, 6], [1, 2, 3], [7, 8, 9]];
        let all = |_: usize| true;
        let mut out = vec![0.0; keys.len() * d];
        let missing = memo.fill(&keys, &all, d, &mut out);
        // The repeated pose is computed once, both rows filled from it.
        assert_eq!(missing.rows, [0, 1, 3]);
        assert_eq!(missing.fills, [(0, 0), (1, 1), (2, 0), (3, 2)]);
        let new: Vec<PoseBits> = missing.rows.iter().map(|&r| keys[r]).collect();
        memo.insert(&new, &missing.memoise, d, &[1.0, 1.5, 2.0, 2.5, 3.0, 3.5]);
        assert_eq!(memo.len(), 3);
        // Rows not to memoise are computed whatever the memo holds, and not kept.
        let not_second = |row: usize| row != 1;
        let mut out = vec![0.0; 3 * d];
        let missing = memo.fill(&[[7, 8, 9], [1, 2, 3], [1, 2, 3]], &not_second, d, &mut out);
        assert_eq!((missing.rows, missing.memoise), (vec![1], vec![false]));
        assert_eq!(out, [3.0, 3.5, 0.0, 0.0, 1.0, 1.5]);
        memo.insert(&[[1, 2, 3]], &[false], d, &[9.0, 9.0]);
        assert_eq!(memo.len(), 3);
        // Past its bytes it starts again empty.
        let capacity = MEMO_BYTES / (4 * d);
        let many: Vec<PoseBits> = (0..capacity as u32).map(|k| [k, 0, 100]).collect();
        memo.insert(&many, &vec![true; capacity], d, &vec![0.0; capacity * d]);
        assert_eq!(memo.len(), capacity);
        memo.insert(&[[1, 1, 1]], &[true], d, &[5.0, 5.0]);
        assert_eq!(memo.len(), 1);
    }
}
