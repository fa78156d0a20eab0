//! Reading and writing NumPy buffers in place: action rows read without a
//! copy, caller-owned output buffers checked (dtype, dimensions,
//! contiguity, writeability) before Rust writes into them.

use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::raise;

/// Copies `value` into `row` clipped to [-1, 1] when it is a contiguous 1-D
/// array of `T` with `row.len()` finite values; false otherwise.
pub fn read_row<T: numpy::Element + Copy + Into<f64>>(
    value: &Bound<'_, PyAny>,
    row: &mut [f32],
) -> bool {
    let Ok(a) = value.cast::<numpy::PyArray1<T>>() else {
        return false;
    };
    if !a.is_contiguous() || a.len() != row.len() {
        return false;
    }
    // Element by element with the GIL held, instead of through a borrow
    // (`readonly`), whose registration and release cost more than the
    // read: nothing else runs between the reads.
    for (k, r) in row.iter_mut().enumerate() {
        match a.get_owned(k).map(Into::into) {
            Some(v) if v.is_finite() => *r = v.clamp(-1.0, 1.0) as f32,
            _ => return false,
        }
    }
    true
}

/// Borrows `value` for writing as the `name` buffer: a writeable,
/// C-contiguous NumPy array of `T` that overlaps no other buffer of the
/// call; anything else is a `ConfigError` naming the buffer.
pub fn writable<'py, T: numpy::Element, D: numpy::ndarray::Dimension>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<numpy::PyReadwriteArray<'py, T, D>> {
    let bad = |why: String| raise("ConfigError", format!("the {name} buffer {why}"), &[]);
    let Ok(a) = value.cast::<numpy::PyArray<T, D>>() else {
        let got = match value.cast::<numpy::PyUntypedArray>() {
            Ok(u) => format!(
                "an array of dtype {} and {} dimensions",
                u.dtype(),
                u.ndim()
            ),
            Err(_) => format!("a {}", value.get_type().name()?),
        };
        return Err(bad(format!(
            "must be a {}-D {} NumPy array, got {got}",
            D::NDIM.unwrap_or(0),
            numpy::dtype::<T>(value.py())
        )));
    };
    if !a.is_c_contiguous() {
        return Err(bad(
            "must be C-contiguous (a Fortran-ordered or strided view was given)".into(),
        ));
    }
    a.try_readwrite().map_err(|e| {
        bad(format!(
            "cannot be written ({e}): it is read-only, or it overlaps another buffer of this call"
        ))
    })
}

pub fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> &'a mut [T] {
    a.as_slice_mut().expect("checked C-contiguous")
}
