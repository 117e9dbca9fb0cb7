//! An env's `ObsSpace` as Python sees it, and its batched buffers as numpy arrays.
//!
//! Fields are taken from the space as the env declares it (names, dtypes, shapes, bounds), so a
//! field the env adds appears in Python without edits here. The one conversion is the optional
//! float depth: a `u16` field named `depth` decoded to metres as the renderer encodes it.
//! Each array is one copy of the field's rows out of the Rust buffer, made in Rust.

use hwmrl_envs::nav::render::decode_depth;
use hwmrl_envs::{ActionSpace, Buffer, DType, FieldSpec, ObsBatch, ObsSpace};
use numpy::{Element, PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One field: the env's spec and, for float depth, the depth range to decode with.
struct Field {
    spec: FieldSpec,
    decode: Option<(f32, f32)>,
}

/// The fields of one space, in the env's order.
pub struct Fields(Vec<Field>);

/// What one field looks like to gymnasium: name, numpy dtype, shape, low, high.
pub type Description = (String, &'static str, Vec<usize>, f64, f64);

/// Which rows to hand out: one env's (shape as the field's) or all (a leading batch axis).
#[derive(Clone, Copy)]
pub enum Rows {
    One(usize),
    All,
}

impl Fields {
    /// `depth_range`: decode `depth` to float metres over this range (`None`: keep `u16`).
    pub fn new(space: &ObsSpace, depth_range: Option<(f32, f32)>) -> Self {
        Fields(
            space
                .fields
                .iter()
                .map(|spec| Field {
                    decode: depth_range
                        .filter(|_| spec.name == "depth" && spec.dtype == DType::U16),
                    spec: spec.clone(),
                })
                .collect(),
        )
    }

    pub fn describe(&self) -> Vec<Description> {
        self.0.iter().map(Field::describe).collect()
    }

    /// `{name: array}` of the given rows of `batch` (a batch of this space).
    pub fn arrays<'py>(
        &self,
        py: Python<'py>,
        batch: &ObsBatch,
        rows: Rows,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for ((field, buf), &n) in self.0.iter().zip(&batch.fields).zip(&batch.row_lens) {
            let (range, mut shape) = match rows {
                Rows::One(i) => (i * n..(i + 1) * n, vec![]),
                Rows::All => (0..batch.batch * n, vec![batch.batch]),
            };
            shape.extend_from_slice(&field.spec.shape);
            let array = match (buf, field.decode) {
                (Buffer::U16(v), Some((lo, hi))) => {
                    let metres: Vec<f32> =
                        v[range].iter().map(|&d| decode_depth(d, lo, hi)).collect();
                    shaped(PyArray1::from_vec(py, metres), &shape)?
                }
                (Buffer::U8(v), _) => shaped(PyArray1::from_slice(py, &v[range]), &shape)?,
                (Buffer::U16(v), _) => shaped(PyArray1::from_slice(py, &v[range]), &shape)?,
                (Buffer::F32(v), _) => shaped(PyArray1::from_slice(py, &v[range]), &shape)?,
            };
            dict.set_item(&field.spec.name, array)?;
        }
        Ok(dict)
    }
}

/// A flat array viewed with `shape` (no copy: the array is contiguous).
fn shaped<'py, T: Element>(
    flat: Bound<'py, PyArray1<T>>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(flat.reshape(shape)?.into_any())
}

impl Field {
    fn describe(&self) -> Description {
        let s = &self.spec;
        let (dtype, lo, hi) = match (s.dtype, self.decode) {
            (_, Some((lo, hi))) => ("float32", lo as f64, hi as f64),
            (DType::U8, None) => ("uint8", 0.0, u8::MAX as f64),
            (DType::U16, None) => ("uint16", 0.0, u16::MAX as f64),
            (DType::F32, None) => ("float32", f64::NEG_INFINITY, f64::INFINITY),
        };
        let bound = |b: Option<f32>, default: f64| b.map_or(default, |v| v as f64);
        let (low, high) = match self.decode {
            Some(_) => (lo, hi),
            None => (bound(s.low, lo), bound(s.high, hi)),
        };
        (s.name.clone(), dtype, s.shape.clone(), low, high)
    }
}

/// Actions of a discrete space (the navigation world's four); 0 for a box.
pub fn num_actions(space: &ActionSpace) -> usize {
    match space {
        ActionSpace::Discrete(n) => *n,
        ActionSpace::Box { .. } => 0,
    }
}

/// `action` as an index of `0..n`, else a `ValueError` (the env would panic on it).
pub fn checked_action(action: i64, n: usize) -> PyResult<usize> {
    usize::try_from(action)
        .ok()
        .filter(|&a| a < n)
        .ok_or_else(|| PyValueError::new_err(format!("action must be in 0..{n}, got {action}")))
}
