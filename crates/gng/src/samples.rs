//! A validated, borrowed view over row-major `f32` data.

use crate::errors::SamplesError;

/// Row-major samples: `len() * dim()` finite values, at least one row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Samples<'a> {
    data: &'a [f32],
    dim: usize,
}

impl<'a> Samples<'a> {
    /// Validates `data` as rows of `dim` finite values.
    pub fn new(data: &'a [f32], dim: usize) -> Result<Self, SamplesError> {
        if dim == 0 {
            return Err(SamplesError::ZeroDimension);
        }
        if data.is_empty() {
            return Err(SamplesError::Empty);
        }
        if !data.len().is_multiple_of(dim) {
            return Err(SamplesError::RaggedLength {
                len: data.len(),
                dim,
            });
        }
        if let Some(index) = data.iter().position(|v| !v.is_finite()) {
            return Err(SamplesError::NotFinite {
                index,
                row: index / dim,
            });
        }
        Ok(Self { data, dim })
    }

    /// Number of rows (at least 1).
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// Always false: an empty set is rejected by [`Samples::new`].
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Values per row.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Row `i`; panics when `i >= len()`.
    pub fn row(&self, i: usize) -> &'a [f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// All rows in order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &'a [f32]> + 'a {
        self.data.chunks_exact(self.dim)
    }

    /// The underlying flat slice.
    pub fn as_flat(&self) -> &'a [f32] {
        self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_each_bad_shape() {
        assert_eq!(Samples::new(&[1.0], 0), Err(SamplesError::ZeroDimension));
        assert_eq!(Samples::new(&[], 2), Err(SamplesError::Empty));
        assert_eq!(
            Samples::new(&[1.0, 2.0, 3.0], 2),
            Err(SamplesError::RaggedLength { len: 3, dim: 2 })
        );
        assert_eq!(
            Samples::new(&[1.0, 2.0, 3.0, f32::NAN], 2),
            Err(SamplesError::NotFinite { index: 3, row: 1 })
        );
    }

    #[test]
    fn rows_split_row_major() {
        let s = Samples::new(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 3).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.row(1), &[4.0, 5.0, 6.0]);
        assert_eq!(s.rows().count(), 2);
    }
}
