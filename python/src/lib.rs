//! `flexid._flexid`: the native half of the `flexid` Python package
//! (pyo3 + maturin). It exposes the host library's own functions — the
//! same code `flexid derive`, `simulate`, `estimate` and `reproduce` run —
//! so that a notebook gets the CLI's numbers to the bit without a process.
//! The Pythonic layer (result objects, NumPy conversion of the JSON
//! documents, docstrings, stubs) is `python/flexid/__init__.py`.
//!
//! Long runs (simulate, estimate, `update_many`, reproduce) release the
//! GIL; every object is `Send + Sync` plain data, so calls from several
//! threads are safe.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use runtime::real::Real;
use runtime::{Method, Status, Step};
use std::path::PathBuf;

use flexid::engine::{HostEstimator, check_method, estimator_for};

create_exception!(
    _flexid,
    ModelError,
    PyValueError,
    "A model file (or TOML text) that cannot be read, validated, derived or discretised: the message names the file, line:column, key and reason."
);

fn model_err(e: impl ToString) -> PyErr {
    ModelError::new_err(e.to_string())
}

fn value_err(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn parse_method(s: Option<&str>) -> PyResult<Option<Method>> {
    Ok(match s {
        None => None,
        Some("ratio") => Some(Method::Ratio),
        Some("lsq") => Some(Method::Lsq),
        Some("iv") => Some(Method::Iv),
        Some("oe") => Some(Method::Oe),
        Some(o) => {
            return Err(value_err(format!(
                "estimator: unknown method `{o}` (expected ratio, lsq, iv or oe)"
            )));
        }
    })
}

fn parse_float(s: &str) -> PyResult<bool> {
    match s {
        "f64" => Ok(false),
        "f32" => Ok(true),
        o => Err(value_err(format!(
            "float: expected \"f64\" or \"f32\", got `{o}`"
        ))),
    }
}

/// A 1-D float64 array argument as a Vec, with its name in every error.
fn f64_array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr: PyReadonlyArray1<'_, f64> = obj.extract().map_err(|_| {
        let what = match obj.getattr("dtype") {
            Ok(dt) => format!(
                "an array of dtype {} and {} dimension(s)",
                dt,
                obj.getattr("ndim")
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
            Err(_) => format!("a {}", obj.get_type()),
        };
        PyTypeError::new_err(format!(
            "{name}: expected a 1-D NumPy array of float64, got {what} (use numpy.asarray(x, dtype=float))"
        ))
    })?;
    let _ = arr.len();
    Ok(arr.as_array().to_vec())
}

fn check_finite(v: &[f64], name: &str) -> PyResult<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value_err(format!(
            "{name}[{i}] = {}: every sample must be finite",
            v[i]
        )));
    }
    Ok(())
}

/// A model file, validated (`flexid.Model`).
#[pyclass(frozen, module = "flexid._flexid")]
struct Model {
    m: model_derive::model::Model,
}

#[pymethods]
impl Model {
    /// Reads a model file (or a shipped model's name, as the CLI does).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        flexid::load::load(&path, &flexid::load::Overrides::default())
            .map(|m| Model { m })
            .map_err(model_err)
    }

    /// Reads a model from TOML text; `name` labels it in messages and is its
    /// default module name.
    #[staticmethod]
    #[pyo3(signature = (text, name = "model"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        model_derive::model::Model::from_str_named(text, &format!("{name}.toml"), name)
            .map(|m| Model { m })
            .map_err(model_err)
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.m.name.clone()
    }

    /// The file (or label) it was read from.
    #[getter]
    fn file(&self) -> String {
        self.m.file.clone()
    }

    /// The sampling period T, s.
    #[getter]
    fn period(&self) -> f64 {
        self.m.period
    }

    /// The file's estimator method.
    #[getter]
    fn method(&self) -> &'static str {
        self.m.estimator.method.as_str()
    }

    /// `flexid derive --json`, as a JSON string.
    fn derive_json(&self, py: Python<'_>) -> PyResult<String> {
        let m = self.m.clone();
        py.allow_threads(move || {
            let disc = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
            let v = flexid::derive_report::derive_json(&disc.derivation, &disc);
            serde_json::to_string(&v).map_err(|e| e.to_string())
        })
        .map_err(model_err)
    }

    /// The discrete estimator of the model with `method` (paper, tustin,
    /// zoh; default: the file's), as a JSON string: the sections of the four
    /// paths `[b0, b1, b2, a0, a1, a2]` and the output-error bank.
    #[pyo3(signature = (method = None))]
    fn discretize_json(&self, py: Python<'_>, method: Option<&str>) -> PyResult<String> {
        let disc = match method {
            None => self.m.filter.discretization,
            Some(s) => model_derive::model::Discretization::parse(s).ok_or_else(|| {
                value_err(format!(
                    "method: unknown discretization `{s}` (expected paper, tustin or zoh)"
                ))
            })?,
        };
        let m = self.m.clone();
        py.allow_threads(move || {
            let d = estimator_codegen::discretize_model(&m, m.estimator.form, disc)
                .map_err(|e| e.to_string())?;
            let names = estimator_codegen::PATH_NAMES;
            let mut sections = serde_json::Map::new();
            for (i, n) in names.iter().enumerate() {
                sections.insert((*n).into(), serde_json::json!(d.sections[i]));
            }
            let bank = d.bank.as_ref().map(|b| {
                serde_json::json!({
                    "hypotheses_kg": b.hypotheses,
                    "dampings": b.dampings,
                    "modes_per_hypothesis": b.modes_per_hypothesis,
                    "sections": b.sections.iter().map(|s| [s.gain, s.a1, s.a2, s.gain_ratio, s.d_a1, s.d_a2]).collect::<Vec<_>>(),
                    "coordinates": b.coordinates.iter().map(|c| [c.0, c.1]).collect::<Vec<_>>(),
                })
            });
            let v = serde_json::json!({
                "model": m.name,
                "period_s": m.period,
                "form": d.form.as_str(),
                "method": d.method.as_str(),
                "sections": sections,
                "f32_max_pole_radius": d.f32_check.max_radius,
                "bank": bank,
            });
            serde_json::to_string(&v).map_err(|e| e.to_string())
        })
        .map_err(model_err)
    }

    /// A stateful runtime estimator of this model.
    #[pyo3(signature = (estimator = None, float = "f64"))]
    fn estimator(
        &self,
        py: Python<'_>,
        estimator: Option<&str>,
        float: &str,
    ) -> PyResult<Estimator> {
        let method = parse_method(estimator)?;
        let f32 = parse_float(float)?;
        let m = self.m.clone();
        let inner = py
            .allow_threads(move || -> Result<Inner, String> {
                let d = estimator_codegen::discretize_default(&m).map_err(|e| e.to_string())?;
                check_method(&d, method)?;
                Ok(if f32 {
                    Inner::F32(Box::new(estimator_for::<f32>(&d, method)))
                } else {
                    Inner::F64(Box::new(estimator_for::<f64>(&d, method)))
                })
            })
            .map_err(model_err)?;
        Ok(Estimator {
            inner: std::sync::Mutex::new(inner),
        })
    }

    fn __repr__(&self) -> String {
        format!("Model(name={:?}, file={:?})", self.m.name, self.m.file)
    }
}

// Boxed: the f64 estimator is twice the f32 one.
enum Inner {
    F64(Box<HostEstimator<f64>>),
    F32(Box<HostEstimator<f32>>),
}

/// One step as plain f64 values.
struct StepValues {
    n: f64,
    d: f64,
    instantaneous: f64,
    mean: f64,
    estimate: f64,
    std: f64,
    accepted: bool,
    converged: Option<(u32, f64)>,
    damping: f64,
    change: f64,
    change_delta: f64,
    rearm: Option<&'static str>,
}

fn values<T: Real>(s: &Step<T>) -> StepValues {
    StepValues {
        n: s.n.to_f64(),
        d: s.d.to_f64(),
        instantaneous: s.instantaneous.to_f64(),
        mean: s.mean.to_f64(),
        estimate: s.estimate.to_f64(),
        std: s.std.to_f64(),
        accepted: s.accepted,
        converged: match s.status {
            Status::Converged { sample, estimate } => Some((sample, estimate.to_f64())),
            Status::Running => None,
        },
        damping: s.damping.to_f64(),
        change: s.change.to_f64(),
        change_delta: s.change_delta.to_f64(),
        rearm: s.rearm.map(|r| r.as_str()),
    }
}

impl Inner {
    fn update(&mut self, theta_m: f64, gamma_c: f64) -> StepValues {
        match self {
            Inner::F64(e) => values(&e.update(theta_m, gamma_c)),
            Inner::F32(e) => values(&e.update(theta_m as f32, gamma_c as f32)),
        }
    }
    fn status(&self) -> Option<(u32, f64)> {
        match self {
            Inner::F64(e) => e.status().map_estimate(|v| v),
            Inner::F32(e) => e.status().map_estimate(|v| v as f64),
        }
    }
}

trait MapEstimate<T> {
    fn map_estimate(self, f: impl Fn(T) -> f64) -> Option<(u32, f64)>;
}

impl<T> MapEstimate<T> for Status<T> {
    fn map_estimate(self, f: impl Fn(T) -> f64) -> Option<(u32, f64)> {
        match self {
            Status::Converged { sample, estimate } => Some((sample, f(estimate))),
            Status::Running => None,
        }
    }
}

/// The runtime's estimator (`model.estimator()`): the same code as the
/// firmware's, on the host.
#[pyclass(module = "flexid._flexid")]
struct Estimator {
    inner: std::sync::Mutex<Inner>,
}

impl Estimator {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        match self.inner.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        }
    }
}

#[pymethods]
impl Estimator {
    /// One sample: θm (rad), Γc (N m). Returns the step as a dict.
    fn update<'py>(
        &self,
        py: Python<'py>,
        theta_m: f64,
        gamma_c: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock().update(theta_m, gamma_c);
        let d = PyDict::new(py);
        d.set_item("n", s.n)?;
        d.set_item("d", s.d)?;
        d.set_item("instantaneous", s.instantaneous)?;
        d.set_item("mean", s.mean)?;
        d.set_item("estimate", s.estimate)?;
        d.set_item("std", s.std)?;
        d.set_item("accepted", s.accepted)?;
        d.set_item("converged", s.converged.is_some())?;
        d.set_item("converged_sample", s.converged.map(|c| c.0))?;
        d.set_item("converged_estimate", s.converged.map(|c| c.1))?;
        d.set_item("damping", s.damping)?;
        d.set_item("change", s.change)?;
        d.set_item("change_delta", s.change_delta)?;
        d.set_item("rearm", s.rearm)?;
        Ok(d)
    }

    /// Every sample of two equally long 1-D float64 arrays, in order (the
    /// GIL released). Returns a dict of arrays, one entry per sample.
    fn update_many<'py>(
        &self,
        py: Python<'py>,
        theta_m: &Bound<'py, PyAny>,
        gamma_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let th = f64_array(theta_m, "theta_m")?;
        let gc = f64_array(gamma_c, "gamma_c")?;
        if th.len() != gc.len() {
            return Err(value_err(format!(
                "theta_m has {} samples, gamma_c {}: they must be equally long",
                th.len(),
                gc.len()
            )));
        }
        let n = th.len();
        let mut guard = self.lock();
        let inner: &mut Inner = &mut guard;
        let out = py.allow_threads(|| {
            let mut est = Vec::with_capacity(n);
            let mut std = Vec::with_capacity(n);
            let mut inst = Vec::with_capacity(n);
            let mut nn = Vec::with_capacity(n);
            let mut dd = Vec::with_capacity(n);
            let mut acc = Vec::with_capacity(n);
            let mut conv = Vec::with_capacity(n);
            for (&a, &b) in th.iter().zip(&gc) {
                let s = inner.update(a, b);
                est.push(s.estimate);
                std.push(s.std);
                inst.push(s.instantaneous);
                nn.push(s.n);
                dd.push(s.d);
                acc.push(s.accepted);
                conv.push(s.converged.is_some());
            }
            (est, std, inst, nn, dd, acc, conv)
        });
        drop(guard);
        let d = PyDict::new(py);
        d.set_item("estimate", out.0.into_pyarray(py))?;
        d.set_item("std", out.1.into_pyarray(py))?;
        d.set_item("instantaneous", out.2.into_pyarray(py))?;
        d.set_item("n", out.3.into_pyarray(py))?;
        d.set_item("d", out.4.into_pyarray(py))?;
        d.set_item("accepted", PyArray1::from_vec(py, out.5))?;
        d.set_item("converged", PyArray1::from_vec(py, out.6))?;
        Ok(d)
    }

    /// Back to the initial state.
    fn reset(&self) {
        match &mut *self.lock() {
            Inner::F64(e) => e.reset(),
            Inner::F32(e) => e.reset(),
        }
    }

    /// A new identification from the next sample (a grasp or a release).
    fn rearm(&self) {
        match &mut *self.lock() {
            Inner::F64(e) => e.rearm(),
            Inner::F32(e) => e.rearm(),
        }
    }

    /// `"running"` or `"converged"`.
    #[getter]
    fn status(&self) -> &'static str {
        if self.lock().status().is_some() {
            "converged"
        } else {
            "running"
        }
    }

    /// The converged payload, kg (None while running).
    #[getter]
    fn estimate_kg(&self) -> Option<f64> {
        self.lock().status().map(|c| c.1)
    }

    /// The 0-based sample at which the rule fired (None while running).
    #[getter]
    fn converged_sample(&self) -> Option<u32> {
        self.lock().status().map(|c| c.0)
    }

    /// Samples processed since the start or the last reset.
    #[getter]
    fn samples(&self) -> u32 {
        match &*self.lock() {
            Inner::F64(e) => e.samples(),
            Inner::F32(e) => e.samples(),
        }
    }

    /// `"f64"` or `"f32"`.
    #[getter]
    fn float(&self) -> &'static str {
        match &*self.lock() {
            Inner::F64(_) => "f64",
            Inner::F32(_) => "f32",
        }
    }
}

/// `flexid simulate`: the report (JSON text) and the sampled signals.
#[pyfunction]
#[pyo3(signature = (model, payload, plant = "single", r#loop = "open", reference = "ramp:1", duration = 2.0, noise_var = 0.0, seed = 0, damping = 0.0, estimator = None, float = "f64", encoder_step = None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    model: &Model,
    payload: f64,
    plant: &str,
    r#loop: &str,
    reference: &str,
    duration: f64,
    noise_var: f64,
    seed: u64,
    damping: Option<f64>,
    estimator: Option<&str>,
    float: &str,
    encoder_step: Option<f64>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let mut r = flexid::simulate::Request::new(payload);
    r.plant = flexid::simulate::parse_plant(plant).map_err(|e| value_err(format!("plant: {e}")))?;
    r.outer = flexid::scenario::Loop::parse(r#loop).ok_or_else(|| {
        value_err(format!(
            "loop: `{}` (expected open, pd or adaptive)",
            r#loop
        ))
    })?;
    r.reference = flexid::simulate::parse_reference(reference)
        .map_err(|e| value_err(format!("reference: {e}")))?;
    r.duration = duration;
    r.noise_var = noise_var;
    r.seed = seed;
    r.damping = damping;
    r.method = parse_method(estimator)?;
    r.f32 = parse_float(float)?;
    r.encoder_step = encoder_step;
    r.record = true;
    let m = model.m.clone();
    let (rep, o) = py
        .allow_threads(move || flexid::simulate::run(&m, &r))
        .map_err(value_err)?;
    let json = serde_json::to_string(&rep).map_err(value_err)?;
    let d = PyDict::new(py);
    let col = |f: fn(&flexid::scenario::Row) -> f64| o.rows.iter().map(f).collect::<Vec<f64>>();
    d.set_item("t", col(|r| r.t).into_pyarray(py))?;
    d.set_item("theta_m_ref", col(|r| r.theta_m_ref).into_pyarray(py))?;
    d.set_item("theta_m", col(|r| r.theta_m).into_pyarray(py))?;
    d.set_item("theta_t", col(|r| r.theta_t).into_pyarray(py))?;
    d.set_item("gamma_c", col(|r| r.gamma_c).into_pyarray(py))?;
    d.set_item("n", col(|r| r.n).into_pyarray(py))?;
    d.set_item("d", col(|r| r.d).into_pyarray(py))?;
    d.set_item("estimate", col(|r| r.estimate).into_pyarray(py))?;
    d.set_item("std", col(|r| r.std).into_pyarray(py))?;
    Ok((json, d))
}

/// `flexid estimate` on arrays: the report (JSON text) and per-sample arrays.
#[pyfunction]
#[pyo3(signature = (model, t, theta_m, gamma_c, estimator = None, float = "f64", period_tolerance = flexid::trace::DEFAULT_PERIOD_TOLERANCE))]
#[allow(clippy::too_many_arguments)]
fn estimate<'py>(
    py: Python<'py>,
    model: &Model,
    t: &Bound<'py, PyAny>,
    theta_m: &Bound<'py, PyAny>,
    gamma_c: &Bound<'py, PyAny>,
    estimator: Option<&str>,
    float: &str,
    period_tolerance: f64,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let trace = flexid::trace::Trace {
        t: f64_array(t, "t")?,
        theta_m: f64_array(theta_m, "theta_m")?,
        gamma_c: f64_array(gamma_c, "gamma_c")?,
    };
    if trace.theta_m.len() != trace.t.len() || trace.gamma_c.len() != trace.t.len() {
        return Err(value_err(format!(
            "t, theta_m and gamma_c must be equally long: {}, {}, {}",
            trace.t.len(),
            trace.theta_m.len(),
            trace.gamma_c.len()
        )));
    }
    check_finite(&trace.t, "t")?;
    check_finite(&trace.theta_m, "theta_m")?;
    check_finite(&trace.gamma_c, "gamma_c")?;
    let req = flexid::estimate::Request {
        method: parse_method(estimator)?,
        f32: parse_float(float)?,
        period_tolerance,
        reference_payload: None,
    };
    let m = model.m.clone();
    let (rep, o, _) = py
        .allow_threads(move || flexid::estimate::run(&m, &trace, "<arrays>", &req))
        .map_err(value_err)?;
    let json = serde_json::to_string(&rep).map_err(value_err)?;
    let d = PyDict::new(py);
    let col = |f: fn(&flexid::trace::TraceRow) -> f64| o.rows.iter().map(f).collect::<Vec<f64>>();
    d.set_item("t", col(|r| r.t).into_pyarray(py))?;
    d.set_item("n", col(|r| r.n).into_pyarray(py))?;
    d.set_item("d", col(|r| r.d).into_pyarray(py))?;
    d.set_item("estimate", col(|r| r.estimate).into_pyarray(py))?;
    d.set_item("std", col(|r| r.std).into_pyarray(py))?;
    Ok((json, d))
}

/// `flexid reproduce --json` for `tables` (the CLI's spellings) with
/// `seeds` Monte Carlo seeds (`None`: the CLI's defaults): the JSON text
/// (no files written).
#[pyfunction]
#[pyo3(signature = (tables, seeds = None, duration = 2.0))]
fn reproduce(
    py: Python<'_>,
    tables: Vec<String>,
    seeds: Option<usize>,
    duration: f64,
) -> PyResult<String> {
    let tables = flexid::reproduce::parse_tables(&tables.join(",")).map_err(value_err)?;
    if seeds == Some(0) {
        return Err(value_err("seeds: must be at least 1"));
    }
    py.allow_threads(move || {
        let r = flexid::reproduce::reproduce_all(&tables, duration, seeds, None, None, &|_| {})?;
        serde_json::to_string(&r.json()).map_err(|e| e.to_string())
    })
    .map_err(value_err)
}

/// The native module.
/// Turns the design cache on, keyed by this extension module (`path`, its
/// file) as the CLI's is by its executable: a command that needs a
/// controller designed before reads it back. The directory and
/// `FLEXID_CACHE=off` are the CLI's. Returns whether it is on.
#[pyfunction]
fn _enable_cache(path: PathBuf) -> bool {
    estimator_codegen::cache::default_dir()
        .is_some_and(|dir| estimator_codegen::cache::enable_for(dir, &path))
}

#[pymodule]
fn _flexid(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Estimator>()?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(_enable_cache, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
