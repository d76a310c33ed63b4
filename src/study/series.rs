//! A run's CSV series (`series.csv`) read back as named columns, an empty cell
//! (a diagnostic undefined at that row: no junction before contact, no cap) kept as
//! `None`, never as a number.

use std::path::Path;

/// The columns of a series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    names: Vec<String>,
    rows: Vec<Vec<Option<f64>>>,
}

impl Series {
    /// Parse the text of a CSV series; `what` names it in errors.
    pub fn parse(text: &str, what: &str) -> Result<Self, String> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines.next().ok_or_else(|| format!("{what}: empty"))?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(format!(
                    "{what}: row {} has {} cells, the header {}",
                    i + 1,
                    cells.len(),
                    names.len()
                ));
            }
            let row = cells
                .iter()
                .zip(&names)
                .map(|(c, n)| {
                    let c = c.trim();
                    if c.is_empty() {
                        Ok(None)
                    } else {
                        c.parse::<f64>()
                            .map(Some)
                            .map_err(|_| format!("{what}: row {}, column {n}: `{c}`", i + 1))
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            rows.push(row);
        }
        Ok(Series { names, rows })
    }

    /// Read `path`.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The column `name`, or why not.
    pub fn column(&self, name: &str) -> Result<Vec<Option<f64>>, String> {
        let k = self
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("the series has no column `{name}`"))?;
        Ok(self.rows.iter().map(|r| r[k]).collect())
    }

    /// The points `(x, y)` of two columns at the rows where both are defined, with
    /// `x` and `y` mapped by `fx`, `fy`.
    pub fn points(
        &self,
        x: &str,
        y: &str,
        fx: impl Fn(f64) -> f64,
        fy: impl Fn(f64) -> f64,
    ) -> Result<Vec<(f64, f64)>, String> {
        let (xs, ys) = (self.column(x)?, self.column(y)?);
        Ok(xs
            .into_iter()
            .zip(ys)
            .filter_map(|(a, b)| Some((fx(a?), fy(b?))))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_cells_are_none_and_points_skip_them() {
        let s = Series::parse("time,theta_L\n0e0,\n0.5,90.5\n1e0,80\n", "t").unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(
            s.column("theta_L").unwrap(),
            vec![None, Some(90.5), Some(80.0)]
        );
        let p = s.points("time", "theta_L", |t| 2.0 * t, |y| y).unwrap();
        assert_eq!(p, vec![(1.0, 90.5), (2.0, 80.0)]);
        assert!(s.column("R").unwrap_err().contains("`R`"));
    }

    #[test]
    fn a_ragged_or_non_numeric_row_is_an_error() {
        assert!(Series::parse("a,b\n1\n", "t")
            .unwrap_err()
            .contains("row 1"));
        assert!(Series::parse("a,b\n1,x\n", "t")
            .unwrap_err()
            .contains("column b"));
        assert!(Series::parse("", "t").is_err());
    }
}
