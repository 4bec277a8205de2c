//! Time histories of one engagement run as a table (`optimize simulate --trace FILE`):
//! CSV or Parquet chosen by the file's extension, columns named with their units.

use std::path::Path;

use polars::prelude::*;

use crate::ReportError;
use crate::atomic::write_atomic;
use crate::tables::{csv_bytes, parquet_bytes};

/// Writes `columns` (name with unit → values, all the same length) to `path`
/// (`.csv` or `.parquet`), atomically.
pub fn write_trace(path: &Path, columns: &[(String, Vec<f64>)]) -> Result<(), ReportError> {
    let table = |source: PolarsError| ReportError::Table {
        path: path.to_path_buf(),
        source,
    };
    let cols: Vec<Column> = columns
        .iter()
        .map(|(name, values)| Column::new(name.as_str().into(), values.clone()))
        .collect();
    let height = columns.first().map(|c| c.1.len()).unwrap_or(0);
    let df = DataFrame::new(height, cols).map_err(table)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = match ext.as_deref() {
        Some("parquet") => parquet_bytes(&df).map_err(table)?,
        Some("csv") => csv_bytes(&df).map_err(table)?,
        _ => {
            return Err(ReportError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "trace files must end in .csv or .parquet",
                ),
            });
        }
    };
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_round_trips_through_parquet() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let cols = vec![
            ("t_s".to_string(), vec![0.0, 0.1, 0.2]),
            ("omega_outer_rad_s".to_string(), vec![1.0, 2.0, 3.0]),
        ];
        write_trace(&p, &cols).unwrap();
        let df = crate::read_parquet(&p).unwrap();
        assert_eq!(df.height(), 3);
        assert_eq!(df.get_column_names(), vec!["t_s", "omega_outer_rad_s"]);
        assert!(write_trace(&dir.path().join("t.txt"), &cols).is_err());
    }
}
