//! Measurements of an episode's numeric streams that several checks (and the episode summary)
//! need, made once per episode on first use and then shared.
//!
//! Each numeric column's finite count, sum, minimum and maximum ([`FiniteColumn`]) were
//! measured three times per episode on the same columns: by `metadata_mismatch` (declared
//! ranges), by `non_finite_values` (is anything not finite?) and by the dataset summary (the
//! action moments). Measuring a column once gives each of them the same numbers: a column's
//! [`FiniteColumn`] does not depend on which other columns are measured with it.

use std::borrow::Cow;
use std::sync::OnceLock;

use roboqc_model::{Episode, NumericData, StreamData};

use crate::series::{FiniteColumn, finite_columns};

/// The shared numeric measurements of one episode (see the module documentation).
#[derive(Debug)]
pub struct NumericMeasures<'a> {
    episode: &'a Episode,
    /// Per stream (as in `episode.streams`): every column's [`FiniteColumn`], once measured.
    finite: Vec<OnceLock<Vec<FiniteColumn>>>,
}

impl<'a> NumericMeasures<'a> {
    /// Nothing measured yet.
    pub fn new(episode: &'a Episode) -> Self {
        Self {
            episode,
            finite: episode.streams.iter().map(|_| OnceLock::new()).collect(),
        }
    }

    /// [`FiniteColumn`] of every column of `data` (column `i` at index `i`), measured on the
    /// first call for each of the episode's streams. Data that is not one of the episode's
    /// streams is measured afresh.
    pub(crate) fn finite_columns(&self, data: &NumericData) -> Cow<'_, [FiniteColumn]> {
        let measure = || {
            let columns: Vec<usize> = (0..data.dims()).collect();
            finite_columns(data.values(), data.dims(), &columns)
        };
        let index = self.episode.streams.iter().position(|stream| {
            matches!(&stream.data, StreamData::Numeric(numeric) if std::ptr::eq(numeric, data))
        });
        match index.and_then(|index| self.finite.get(index)) {
            Some(cell) => Cow::Borrowed(cell.get_or_init(measure).as_slice()),
            None => Cow::Owned(measure()),
        }
    }
}

#[cfg(test)]
mod tests {
    use roboqc_model::{Stream, Timestamps};

    use super::*;

    fn numeric(name: &str, dims: usize, values: Vec<f64>) -> Stream {
        let rows = values.len() / dims;
        Stream {
            name: name.to_owned(),
            timestamps: Timestamps::nominal(rows, 10.0),
            frame_index: None,
            unit: None,
            data: StreamData::Numeric(NumericData::new(dims, values, Vec::new()).unwrap()),
        }
    }

    fn data(stream: &Stream) -> &NumericData {
        match &stream.data {
            StreamData::Numeric(numeric) => numeric,
            StreamData::Frames(_) => unreachable!(),
        }
    }

    #[test]
    fn columns_are_measured_once_per_stream_and_match_a_direct_measurement() {
        let episode = Episode {
            streams: vec![
                numeric("a", 3, vec![1.0, f64::NAN, -2.0, 4.0, 5.0, f64::INFINITY]),
                numeric("b", 1, vec![-0.0, 2.5]),
            ],
            ..Episode::default()
        };
        let measures = NumericMeasures::new(&episode);
        let a = data(&episode.streams[0]);
        let first = measures.finite_columns(a);
        assert!(matches!(first, Cow::Borrowed(_)));
        assert_eq!(
            &*first,
            finite_columns(a.values(), 3, &[0, 1, 2]).as_slice()
        );
        assert_eq!(first[1].count, 1);
        assert_eq!(first[2].max.to_bits(), (-2.0_f64).to_bits());
        // The second call returns the same measurement, not a new one.
        let again = measures.finite_columns(a);
        assert_eq!(first.as_ptr(), again.as_ptr());
        let b = measures.finite_columns(data(&episode.streams[1]));
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].sum.to_bits(), 2.5_f64.to_bits());
        // Data from elsewhere (an equal copy) is measured afresh, with the same result.
        let copy = a.clone();
        let fresh = measures.finite_columns(&copy);
        assert!(matches!(fresh, Cow::Owned(_)));
        assert_eq!(*fresh, *first);
    }
}
