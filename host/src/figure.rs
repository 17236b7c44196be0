//! Figures as data: panels of time series with labels, reference lines and
//! axis options. Building a figure needs no plotting library; drawing it to
//! SVG/PNG is `plot::render` (cargo feature `plot`, on by default).

/// One line: `y[i]` against `x[i]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
}

impl Series {
    /// A series named `label`.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
        }
    }
}

/// One set of axes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// The lines drawn.
    pub series: Vec<Series>,
    /// Dashed horizontal reference lines (label, y), e.g. the true payload.
    pub hlines: Vec<(String, f64)>,
    /// Fixed y range (data units, `lo < hi`, both > 0 on a log panel);
    /// `None`: the plot's robust automatic range.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis (non-positive values are skipped).
    pub log_y: bool,
}

impl Panel {
    /// An empty panel.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }
    /// Adds a series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
    /// Adds a dashed horizontal line.
    pub fn with_hline(mut self, label: impl Into<String>, y: f64) -> Self {
        self.hlines.push((label.into(), y));
        self
    }
    /// Fixes the y range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Logarithmic y axis.
    pub fn with_log_y(mut self, log_y: bool) -> Self {
        self.log_y = log_y;
        self
    }
}

/// Panels in a grid of `columns` columns (row-major; 0 or 1: stacked vertically).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figure {
    /// Figure title.
    pub title: String,
    /// Panels, row-major.
    pub panels: Vec<Panel>,
    /// Grid columns.
    pub columns: usize,
}

impl Figure {
    /// An empty figure.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            panels: Vec::new(),
            columns: 1,
        }
    }
    /// Columns of the panel grid.
    pub fn with_columns(mut self, columns: usize) -> Self {
        self.columns = columns;
        self
    }
    /// Adds a panel.
    pub fn with_panel(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }
}
