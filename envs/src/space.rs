//! Observation and action spaces, and the batched structure-of-arrays buffers that hold
//! observations for many envs at once.

use serde::{Deserialize, Serialize};

/// Element type of one observation field. Images stay compact (`U8` / `U16`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DType {
    F32,
    U8,
    U16,
}

/// One named array of a (dict) observation, e.g. `rgb` [3, 64, 64] u8 or `goal` [2] f32.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldSpec {
    pub name: String,
    pub shape: Vec<usize>,
    pub dtype: DType,
    /// Bounds of the values, for documentation and normalisation (`None` = unbounded).
    pub low: Option<f32>,
    pub high: Option<f32>,
}

impl FieldSpec {
    pub fn new(name: &str, shape: &[usize], dtype: DType) -> Self {
        Self {
            name: name.to_string(),
            shape: shape.to_vec(),
            dtype,
            low: None,
            high: None,
        }
    }

    pub fn bounded(mut self, low: f32, high: f32) -> Self {
        self.low = Some(low);
        self.high = Some(high);
        self
    }

    /// Number of scalars in one observation of this field.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A dict-of-arrays observation space; a plain `Box` observation is a one-field space.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObsSpace {
    pub fields: Vec<FieldSpec>,
}

impl ObsSpace {
    pub fn new(fields: Vec<FieldSpec>) -> Self {
        Self { fields }
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|f| f.name == name)
    }

    pub fn field(&self, name: &str) -> Option<&FieldSpec> {
        self.fields.iter().find(|f| f.name == name)
    }
}

/// What an env accepts as action.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ActionSpace {
    Discrete(usize),
    Box { low: Vec<f32>, high: Vec<f32> },
}

impl ActionSpace {
    /// Scalars per action: 1 for discrete (the index), the dimension for a box.
    pub fn dim(&self) -> usize {
        match self {
            ActionSpace::Discrete(_) => 1,
            ActionSpace::Box { low, .. } => low.len(),
        }
    }
}

/// The storage of one field for a whole batch: `[batch, ...shape]`, row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Buffer {
    F32(Vec<f32>),
    U8(Vec<u8>),
    U16(Vec<u16>),
}

impl Buffer {
    fn zeros(dtype: DType, len: usize) -> Self {
        match dtype {
            DType::F32 => Buffer::F32(vec![0.0; len]),
            DType::U8 => Buffer::U8(vec![0; len]),
            DType::U16 => Buffer::U16(vec![0; len]),
        }
    }

    /// The buffer as f32 values (u8 / u16 are widened, not rescaled).
    pub fn to_f32(&self) -> Vec<f32> {
        match self {
            Buffer::F32(v) => v.clone(),
            Buffer::U8(v) => v.iter().map(|&x| x as f32).collect(),
            Buffer::U16(v) => v.iter().map(|&x| x as f32).collect(),
        }
    }

    fn copy_row(&mut self, dst_row: usize, src: &Buffer, src_row: usize, row_len: usize) {
        let (d, s) = (dst_row * row_len, src_row * row_len);
        match (self, src) {
            (Buffer::F32(a), Buffer::F32(b)) => {
                a[d..d + row_len].copy_from_slice(&b[s..s + row_len])
            }
            (Buffer::U8(a), Buffer::U8(b)) => a[d..d + row_len].copy_from_slice(&b[s..s + row_len]),
            (Buffer::U16(a), Buffer::U16(b)) => {
                a[d..d + row_len].copy_from_slice(&b[s..s + row_len])
            }
            _ => panic!("copy_row between buffers of different dtypes"),
        }
    }
}

/// Mutable view of one env's row of one field.
pub enum FieldMut<'a> {
    F32(&'a mut [f32]),
    U8(&'a mut [u8]),
    U16(&'a mut [u16]),
}

impl<'a> FieldMut<'a> {
    pub fn f32(&mut self) -> &mut [f32] {
        match self {
            FieldMut::F32(s) => s,
            _ => panic!("field is not f32"),
        }
    }
    pub fn u8(&mut self) -> &mut [u8] {
        match self {
            FieldMut::U8(s) => s,
            _ => panic!("field is not u8"),
        }
    }
    pub fn u16(&mut self) -> &mut [u16] {
        match self {
            FieldMut::U16(s) => s,
            _ => panic!("field is not u16"),
        }
    }
}

/// Where an env writes one observation: one mutable row per field, in `ObsSpace` order.
pub struct ObsMut<'a> {
    pub fields: Vec<FieldMut<'a>>,
}

impl<'a> ObsMut<'a> {
    pub fn field(&mut self, index: usize) -> &mut FieldMut<'a> {
        &mut self.fields[index]
    }
}

/// Observations of `batch` envs, one contiguous buffer per field (structure of arrays), so a
/// field becomes one tensor without per-env copies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsBatch {
    pub batch: usize,
    pub row_lens: Vec<usize>,
    pub fields: Vec<Buffer>,
}

impl ObsBatch {
    pub fn zeros(space: &ObsSpace, batch: usize) -> Self {
        let row_lens: Vec<usize> = space.fields.iter().map(FieldSpec::len).collect();
        let fields = space
            .fields
            .iter()
            .zip(&row_lens)
            .map(|(f, &n)| Buffer::zeros(f.dtype, n * batch))
            .collect();
        Self {
            batch,
            row_lens,
            fields,
        }
    }

    /// A view of row `i` for an env to write into.
    pub fn row_mut(&mut self, i: usize) -> ObsMut<'_> {
        let fields = self
            .fields
            .iter_mut()
            .zip(&self.row_lens)
            .map(|(buf, &n)| match buf {
                Buffer::F32(v) => FieldMut::F32(&mut v[i * n..(i + 1) * n]),
                Buffer::U8(v) => FieldMut::U8(&mut v[i * n..(i + 1) * n]),
                Buffer::U16(v) => FieldMut::U16(&mut v[i * n..(i + 1) * n]),
            })
            .collect();
        ObsMut { fields }
    }

    /// Split into per-row views, so workers can fill disjoint rows in parallel.
    pub fn rows_mut(&mut self) -> Vec<ObsMut<'_>> {
        let batch = self.batch;
        let mut rows: Vec<Vec<FieldMut<'_>>> = (0..batch).map(|_| Vec::new()).collect();
        for (buf, &n) in self.fields.iter_mut().zip(&self.row_lens) {
            match buf {
                Buffer::F32(v) => push_chunks(&mut rows, v, n, FieldMut::F32),
                Buffer::U8(v) => push_chunks(&mut rows, v, n, FieldMut::U8),
                Buffer::U16(v) => push_chunks(&mut rows, v, n, FieldMut::U16),
            }
        }
        rows.into_iter().map(|fields| ObsMut { fields }).collect()
    }

    /// Copy row `src_row` of `src` into row `dst_row` of `self`.
    pub fn copy_row_from(&mut self, dst_row: usize, src: &ObsBatch, src_row: usize) {
        for ((dst, s), &n) in self.fields.iter_mut().zip(&src.fields).zip(&self.row_lens) {
            dst.copy_row(dst_row, s, src_row, n);
        }
    }

    /// A zeroed batch of `batch` rows with the same fields as `self`.
    pub fn empty_like(&self, batch: usize) -> ObsBatch {
        let fields = self
            .fields
            .iter()
            .zip(&self.row_lens)
            .map(|(b, &n)| match b {
                Buffer::F32(_) => Buffer::F32(vec![0.0; n * batch]),
                Buffer::U8(_) => Buffer::U8(vec![0; n * batch]),
                Buffer::U16(_) => Buffer::U16(vec![0; n * batch]),
            })
            .collect();
        ObsBatch {
            batch,
            row_lens: self.row_lens.clone(),
            fields,
        }
    }

    /// A batch holding only the given rows of `self`, in that order.
    pub fn select_rows(&self, rows: &[usize]) -> ObsBatch {
        gather_rows(std::slice::from_ref(self), rows.iter().map(|&r| (0, r)))
    }
}

/// Rows `(batch index, row)` of several batches with the same fields, stacked in order (to
/// assemble minibatches from a rollout stored one batch per step).
pub fn gather_rows(
    batches: &[ObsBatch],
    rows: impl ExactSizeIterator<Item = (usize, usize)>,
) -> ObsBatch {
    let mut out = batches[0].empty_like(rows.len());
    for (dst, (b, r)) in rows.enumerate() {
        out.copy_row_from(dst, &batches[b], r);
    }
    out
}

fn push_chunks<'a, T>(
    rows: &mut [Vec<FieldMut<'a>>],
    v: &'a mut [T],
    n: usize,
    wrap: fn(&'a mut [T]) -> FieldMut<'a>,
) {
    if n == 0 {
        for row in rows.iter_mut() {
            row.push(wrap(&mut []));
        }
        return;
    }
    for (row, chunk) in rows.iter_mut().zip(v.chunks_mut(n)) {
        row.push(wrap(chunk));
    }
}
