//! Numeric CSV files: a header row, then one row of numbers per time step.

use anyhow::{Result, bail};
use std::path::Path;

/// A parsed numeric table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

/// Read `path`; every row must have the header's column count (or `expect_columns` when
/// given) and every cell must be a finite number. Errors name the line and column.
pub fn read_numeric(path: &Path, expect_columns: Option<usize>) -> Result<Table> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let name = path.display();
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, head)) = lines.next() else { bail!("{name} is empty: expected a header row and rows of numbers") };
    let header: Vec<String> = head.split(',').map(|h| h.trim().to_string()).collect();
    if let Some(n) = expect_columns
        && header.len() != n
    {
        bail!("{name}: the header has {} columns but {n} are needed (one per action dimension)", header.len());
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            bail!("{name} line {}: {} columns, the header has {}", i + 1, cells.len(), header.len());
        }
        let mut row = Vec::with_capacity(cells.len());
        for (j, c) in cells.iter().enumerate() {
            match c.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => bail!(
                    "{name} line {} column {} ('{}'): '{}' is not a finite number",
                    i + 1,
                    j + 1,
                    header[j],
                    c.trim()
                ),
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        bail!("{name} has a header but no rows");
    }
    Ok(Table { header, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(f.path(), text).unwrap();
        f
    }

    #[test]
    fn reads_numbers_and_names_bad_cells_and_counts() {
        let t = read_numeric(file("a,b\n1,2\n3.5,-4e-1\n").path(), Some(2)).unwrap();
        assert_eq!(t.rows, vec![vec![1.0, 2.0], vec![3.5, -0.4]]);
        let e = read_numeric(file("a,b\n1,x\n").path(), None).unwrap_err().to_string();
        assert!(e.contains("line 2 column 2") && e.contains("'x'"), "{e}");
        let e = read_numeric(file("a,b\n1,2,3\n").path(), None).unwrap_err().to_string();
        assert!(e.contains("line 2: 3 columns"), "{e}");
        let e = read_numeric(file("a\n1\n").path(), Some(2)).unwrap_err().to_string();
        assert!(e.contains("1 columns but 2"), "{e}");
    }
}
