//! The Python package `ergc` (PyO3, abi3 from Python 3.9): the library's pipeline
//! ([`ergc::pipeline`]) with numpy arrays in and out. Nothing is computed here that the library
//! does not compute for the command line: every function below is one pipeline call plus the
//! conversion of its result, so numbers equal the CLI's (`docs/python.md`).
//!
//! - `load`/`loads` → `Mission` ([`pipeline::load_bytes`]); problems raise `CheckError`, whose
//!   `diagnostics` are the objects of `ergc check --message-format json`.
//! - `simulate` → `Run` ([`pipeline::simulate`]): verdicts, `report` (the dict of
//!   `report.json`), `trace` (the columns of `trace.csv` as arrays), `plan` (`Plan`: g_nom and
//!   the waypoints as arrays, [`ergc::compile::Plan`]; also `Mission.plan`).
//! - `robustness`: a formula or a mission's spec on numpy columns ([`monitor::evaluate_view`]).
//! - `Controller` ([`ergc::sim::Controller`]): `step(t, x) → u` from the caller's own loop.
//! - `sweep`/`sweep_csv`/`merge_sweeps` ([`pipeline::sweep()`], [`pipeline::shard`]), `tune`
//!   ([`pipeline::tune()`]).
//!
//! Long calls (simulate, sweep, tune) release the GIL; sweep and tune run on a worker thread
//! while the calling thread asks Python for pending signals every [`SIGNAL_POLL`], so Ctrl-C
//! stops them between runs (sweep) or iterations (tune) and raises `KeyboardInterrupt`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use ergc::check::typed::{Controller, Mission as Checked};
use ergc::diagnostics::{Diagnostic, Files};
use ergc::monitor::{self, EvalOptions, Final, MonitorOptions, SampleError, Semantics, TraceView, Workspace};
use ergc::pipeline::{self, shard, ControllerSet, Grid, LoadOptions, Loaded, ParamGrid, SweepOptions};
use ergc::report::columns::{self, Column, Columns};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

create_exception!(
    ergc,
    CheckError,
    PyException,
    "A mission (or a sweep's shards) that ergc rejects. `diagnostics` holds one dict per problem: the objects `ergc check --message-format json` prints (code, severity, message, file, start/end line and column, labels, notes, help)."
);

/// How often a long call asks Python whether a signal (Ctrl-C) is pending.
pub const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// A JSON value as the Python object `json.loads` would give (numbers spelled `"nan"`, `"inf"`
/// by `ergc::number` stay strings, as in the files).
fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64(), n.as_f64()) {
            (Some(i), _, _) => i.into_pyobject(py)?.into_any(),
            (_, Some(u), _) => u.into_pyobject(py)?.into_any(),
            (_, _, Some(f)) => f.into_pyobject(py)?.into_any(),
            _ => py.None().into_bound(py),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a.iter().map(|x| to_py(py, x)).collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| PyRuntimeError::new_err(format!("internal JSON: {e}")))?;
    to_py(py, &v)
}

/// The diagnostics as the dicts of `--message-format json`.
fn diagnostics_to_py<'py>(py: Python<'py>, files: &Files, diagnostics: &[Diagnostic]) -> PyResult<Bound<'py, PyList>> {
    let items = diagnostics.iter().map(|d| json_to_py(py, &files.json(d))).collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

/// `CheckError` carrying `diagnostics`; its message is the diagnostics in the short format.
fn check_error(py: Python<'_>, files: &Files, diagnostics: &[Diagnostic]) -> PyErr {
    let text = files.render(diagnostics, ergc::diagnostics::MessageFormat::Short, false);
    let err = CheckError::new_err(text.trim_end().to_string());
    match diagnostics_to_py(py, files, diagnostics) {
        Ok(list) => match err.value(py).setattr("diagnostics", list) {
            Ok(()) => err,
            Err(e) => e,
        },
        Err(e) => e,
    }
}

fn parse_controller(name: &str) -> PyResult<Controller> {
    name.parse().map_err(|_| PyValueError::new_err(format!("controller must be 'erg' or 'hocbf', not {name:?}")))
}

/// A loaded mission: parsed, checked and compiled (what `ergc compile` prints, as `program`).
/// Pickles as its source and load options, so process pools and Dask can ship it.
#[pyclass(module = "ergc", frozen)]
struct Mission {
    loaded: Loaded,
    files: Files,
    path: Option<String>,
    overrides: Vec<(String, f64)>,
    controller_override: Option<Controller>,
}

#[pymethods]
impl Mission {
    /// The mission's name (the file stem, as the CLI names it).
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.mission.name
    }

    /// The file it was loaded from (`None` for `loads`).
    #[getter]
    fn path(&self) -> Option<&str> {
        self.path.as_deref()
    }

    /// The source text.
    #[getter]
    fn source(&self) -> &str {
        &self.loaded.source
    }

    /// Every `param` and its value after the overrides given to `load`.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in &self.loaded.mission.params {
            d.set_item(&p.name, p.value)?;
        }
        Ok(d)
    }

    /// The overrides given to `load` (`params=`).
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.overrides {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The controller `simulate` runs by default: `"erg"` or `"hocbf"`.
    #[getter]
    fn controller(&self) -> &'static str {
        self.loaded.controller().name()
    }

    /// The compiled program as a dict (`ergc compile --emit json`).
    #[getter]
    fn program<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.loaded.program).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }

    /// The plan the compiler made: g_nom(t) and the reach stages' waypoints.
    #[getter]
    fn plan(&self) -> Plan {
        Plan::of(&self.loaded.program)
    }

    /// The warnings of checking and compiling, as the dicts of `--message-format json`.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        diagnostics_to_py(py, &self.files, &self.loaded.warnings)
    }

    fn __repr__(&self) -> String {
        format!("<ergc.Mission {:?}, controller {:?}>", self.loaded.mission.name, self.loaded.controller().name())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let module = py.import("ergc")?;
        let rebuild = module.getattr("_rebuild")?;
        let overrides = self.overrides(py)?;
        let controller = self.controller_override.map(Controller::name);
        let args = (self.loaded.source.as_str(), self.loaded.mission.name.as_str(), self.path.as_deref(), overrides, controller);
        PyTuple::new(py, [rebuild.into_any(), args.into_pyobject(py)?.into_any()])
    }
}

fn overrides_of(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    if let Some(d) = params {
        for (k, v) in d.iter() {
            let name: String = k.extract().map_err(|_| PyTypeError::new_err("params keys must be str"))?;
            let value: f64 = v.extract().map_err(|_| PyTypeError::new_err(format!("params[{name:?}] must be a number")))?;
            if !value.is_finite() {
                return Err(PyValueError::new_err(format!("params[{name:?}] = {value} is not finite")));
            }
            out.push((name, value));
        }
    }
    Ok(out)
}

fn load_source(
    py: Python<'_>,
    label: String,
    bytes: Vec<u8>,
    name: String,
    path: Option<String>,
    overrides: Vec<(String, f64)>,
    controller: Option<Controller>,
) -> PyResult<Mission> {
    let mut files = Files::default();
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let id = files.add(label, text);
    let options = LoadOptions { name, overrides: overrides.clone(), controller, ..LoadOptions::default() };
    match py.detach(|| pipeline::load_bytes(id, &bytes, &options)) {
        Ok(loaded) => Ok(Mission { loaded, files, path, overrides, controller_override: controller }),
        Err(diagnostics) => Err(check_error(py, &files, &diagnostics)),
    }
}

/// The mission name of a path: its stem (`mission` without one), as the CLI names it.
fn stem(path: &str) -> String {
    std::path::Path::new(path).file_stem().map_or_else(|| "mission".to_string(), |s| s.to_string_lossy().into_owned())
}

/// Loads (parses, checks, compiles) the mission file `path`.
#[pyfunction]
#[pyo3(signature = (path, *, params = None, controller = None))]
fn load(py: Python<'_>, path: &Bound<'_, PyAny>, params: Option<&Bound<'_, PyDict>>, controller: Option<&str>) -> PyResult<Mission> {
    let fspath = py.import("os")?.getattr("fspath")?.call1((path,))?;
    let path: String = fspath.extract().map_err(|_| PyTypeError::new_err("path must be a str or os.PathLike of str"))?;
    let controller = controller.map(parse_controller).transpose()?;
    let overrides = overrides_of(params)?;
    let bytes = std::fs::read(&path).map_err(|e| PyOSError::new_err(format!("cannot read {path:?}: {e}")))?;
    load_source(py, path.clone(), bytes, stem(&path), Some(path), overrides, controller)
}

/// Loads a mission from its source text (diagnostics name the file `name`).
#[pyfunction]
#[pyo3(signature = (source, *, name = "mission", params = None, controller = None))]
fn loads(py: Python<'_>, source: &str, name: &str, params: Option<&Bound<'_, PyDict>>, controller: Option<&str>) -> PyResult<Mission> {
    let controller = controller.map(parse_controller).transpose()?;
    let overrides = overrides_of(params)?;
    load_source(py, name.to_string(), source.as_bytes().to_vec(), name.to_string(), None, overrides, controller)
}

/// Unpickling: the source loaded again with the same options.
#[pyfunction]
#[pyo3(signature = (source, name, path, params, controller))]
fn _rebuild(
    py: Python<'_>,
    source: &str,
    name: &str,
    path: Option<String>,
    params: &Bound<'_, PyDict>,
    controller: Option<&str>,
) -> PyResult<Mission> {
    let controller = controller.map(parse_controller).transpose()?;
    let label = path.clone().unwrap_or_else(|| name.to_string());
    load_source(py, label, source.as_bytes().to_vec(), name.to_string(), path, overrides_of(Some(params))?, controller)
}

/// Named columns as a dict of numpy arrays (a flag or count that is absent becomes `False` /
/// −1; the `status` column says why a sweep run has none).
fn columns_to_py<'py>(py: Python<'py>, columns: Columns) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, c) in columns {
        match c {
            Column::Float(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Int(v) => d.set_item(name, PyArray1::from_vec(py, v.into_iter().map(|x| x.map_or(-1, |x| x as i64)).collect()))?,
            Column::Bool(v) => d.set_item(name, PyArray1::from_vec(py, v.into_iter().map(|x| x.unwrap_or(false)).collect()))?,
            Column::Text(v) => {
                let np = py.import("numpy")?;
                d.set_item(name, np.getattr("array")?.call1((PyList::new(py, v)?, "str"))?)?
            }
        }
    }
    Ok(d)
}

/// Rows of `p` numbers as an `(n, p)` array (`(0, p)` when there are none).
fn rows_to_py<'py>(py: Python<'py>, rows: &[Vec<f64>], p: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rows.is_empty() {
        return Ok(PyArray2::<f64>::zeros(py, [0, p], false));
    }
    PyArray2::from_vec2(py, rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The plan of a compiled mission ([`ergc::compile::Plan`], docs/method.md#planning): the
/// governor's nominal path g_nom(t) the guide tracks, and one waypoint per reach stage (its
/// target, t* and the planned route to it). Safety does not depend on it.
#[pyclass(module = "ergc", frozen)]
struct Plan {
    plan: ergc::compile::Plan,
    p: usize,
}

#[pymethods]
impl Plan {
    /// g_nom's sample times, shape `(n,)` (empty without a guide).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.plan.t)
    }
    /// g_nom at those times, shape `(n, p)`.
    #[getter]
    fn g<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_to_py(py, &self.plan.g, self.p)
    }
    /// The waypoints (each reach stage's target), shape `(k, p)`.
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.plan.waypoints.iter().map(|w| w.point.clone()).collect();
        rows_to_py(py, &rows, self.p)
    }
    /// Each waypoint's t*, the time its stage is timed to complete, shape `(k,)`.
    #[getter]
    fn waypoint_t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.plan.waypoints.iter().map(|w| w.t).collect())
    }
    /// Each waypoint's task, an index into `program["tasks"]`.
    #[getter]
    fn tasks(&self) -> Vec<usize> {
        self.plan.waypoints.iter().map(|w| w.task).collect()
    }
    /// Each waypoint's planned route (shape `(m, p)`; `(0, p)` for a straight pull).
    #[getter]
    fn routes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        self.plan.waypoints.iter().map(|w| rows_to_py(py, &w.route, self.p)).collect()
    }
    fn __repr__(&self) -> String {
        let span = match (self.plan.t.first(), self.plan.t.last()) {
            (Some(a), Some(b)) => format!("g_nom over [{a}, {b}] s ({} samples)", self.plan.t.len()),
            _ => "no guide".to_string(),
        };
        format!("<ergc.Plan {span}, {} waypoints>", self.plan.waypoints.len())
    }
}

impl Plan {
    fn of(program: &ergc::compile::Program) -> Plan {
        Plan { plan: program.plan(), p: program.plant.p }
    }
}

/// One finished run (`ergc simulate`).
#[pyclass(module = "ergc", frozen)]
struct Run {
    run: pipeline::Run,
    program: ergc::compile::Program,
    /// The mission's check and compile warnings, each as one `--message-format json` object.
    diagnostics: Vec<String>,
}

#[pymethods]
impl Run {
    /// `"erg"` or `"hocbf"`.
    #[getter]
    fn controller(&self) -> &'static str {
        self.run.controller.name()
    }
    /// The report's safety verdict.
    #[getter]
    fn safe(&self) -> bool {
        self.run.report.verdict.safe
    }
    /// The report's satisfaction verdict.
    #[getter]
    fn satisfied(&self) -> bool {
        self.run.report.verdict.satisfied
    }
    /// Safe and satisfied (the CLI's exit status 0).
    #[getter]
    fn success(&self) -> bool {
        self.run.success()
    }
    /// The spec's robustness on the agent's output at t = 0.
    #[getter]
    fn robustness(&self) -> f64 {
        self.run.report.agent.robustness
    }
    /// The spec's conjuncts on the agent's output (`report["agent"]["conjuncts"]`).
    #[getter]
    fn conjuncts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.run.report.agent.conjuncts).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }
    /// `report.json` as a dict (with the `vehicle` section for a quadrotor).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.run.report_json().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }
    /// What checking and compiling said before the run (W0311's slack estimate, …): the dicts
    /// of `--message-format json`, as `ergc.CheckError.diagnostics` has them; empty when nothing
    /// was said. `report["compile_events"]` holds the same warnings in report.json's form.
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self.diagnostics.iter().map(|d| json_to_py(py, d)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }
    /// The plan that guided the run's governor (`Mission.plan`); `None` for a run without a
    /// governor (the HOCBF baseline does not follow it).
    #[getter]
    fn plan(&self) -> Option<Plan> {
        (!self.run.trace.g.is_empty()).then(|| Plan::of(&self.program))
    }
    /// The columns of `trace.csv` as numpy arrays.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        columns_to_py(py, columns::trace_columns(&self.program, &self.run.trace))
    }
    fn __repr__(&self) -> String {
        let v = &self.run.report.verdict;
        format!(
            "<ergc.Run {} safe={} satisfied={} robustness={}>",
            self.run.controller.name(),
            v.safe,
            v.satisfied,
            self.run.report.agent.robustness
        )
    }
}

/// Simulates `mission` with `controller` (default: the mission's), as `ergc simulate`.
#[pyfunction]
#[pyo3(signature = (mission, controller = None))]
fn simulate(py: Python<'_>, mission: &Mission, controller: Option<&str>) -> PyResult<Run> {
    let controller = match controller {
        Some(c) => parse_controller(c)?,
        None => mission.loaded.controller(),
    };
    let loaded = &mission.loaded;
    match py.detach(|| pipeline::simulate(loaded, controller)) {
        Ok(run) => {
            let diagnostics = loaded.warnings.iter().map(|d| mission.files.json(d)).collect();
            Ok(Run { run, program: loaded.program.clone(), diagnostics })
        }
        Err(e) => match e.diagnostic() {
            Some(d) => Err(check_error(py, &mission.files, &[d])),
            None => Err(PyRuntimeError::new_err(e.to_string())),
        },
    }
}

/// The ERG-CBF controller of a mission, stepped by the caller's own loop
/// ([`ergc::sim::Controller`], docs/method.md#the-controller-in-a-users-loop): `step(t, x)` takes
/// the measured state and returns the input; Δ and the safe step use the measured state, and a
/// measured Δ < 0 holds the governor (status `"dsm_negative"`, event E0501). `step` releases the
/// GIL.
#[pyclass(module = "ergc", name = "Controller")]
struct PyController {
    inner: ergc::sim::Controller<'static>,
    /// Each conjunct's clause as written (the task's span in the mission's source).
    clauses: Vec<String>,
}

fn step_error(e: &ergc::sim::StepError) -> PyErr {
    match e {
        ergc::sim::StepError::StateLength { .. } | ergc::sim::StepError::Time { .. } => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

#[pymethods]
impl PyController {
    /// The controller of `mission`'s compiled program, at its initial governor.
    #[new]
    fn new(mission: &Mission) -> Self {
        let program = mission.loaded.program.clone();
        let source = &mission.loaded.source;
        let clauses = program.tasks.iter().map(|t| source.get(t.origin.range()).unwrap_or("").to_string()).collect();
        PyController { inner: ergc::sim::Controller::owned(program), clauses }
    }

    /// One control step at time `t` with the measured state `x` (the plant's n components):
    /// returns the input u (m components) to apply until the next step, one `dt` later.
    /// Raises ValueError for a state of the wrong length or a time earlier than the previous
    /// step's, RuntimeError (E0504, E0508) for a non-finite or diverged state; the governor is not
    /// moved then.
    fn step<'py>(&mut self, py: Python<'py>, t: f64, x: PyArrayLike1<'py, f64, AllowTypeChange>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: Vec<f64> = x.as_array().to_vec();
        let inner = &mut self.inner;
        let u = py.detach(|| inner.step(t, &x).map(<[f64]>::to_vec));
        match u {
            Ok(u) => Ok(PyArray1::from_vec(py, u)),
            Err(e) => Err(step_error(&e)),
        }
    }

    /// Whether the input `a`, held over the current step instead of `step`'s own, is admitted
    /// (docs/method.md#admitting-another-input): the last step was safe, `a` is within the plant's
    /// bound, and on the model Δ ≥ 0 at 10 points of the step, the last with g_next. Call it after
    /// `step`. Returns `{"admitted": bool, "reason": str or None, "min_dsm": float}`; moves nothing.
    fn admit<'py>(&mut self, py: Python<'py>, a: PyArrayLike1<'py, f64, AllowTypeChange>) -> PyResult<Bound<'py, PyDict>> {
        let a: Vec<f64> = a.as_array().to_vec();
        let inner = &mut self.inner;
        let verdict = py.detach(|| inner.admit(&a));
        let d = PyDict::new(py);
        d.set_item("admitted", verdict.admitted())?;
        d.set_item("reason", verdict.refusal.as_ref().map(ToString::to_string))?;
        d.set_item("min_dsm", verdict.min_dsm)?;
        Ok(d)
    }

    /// Back to the start: g = g₀, every conjunct active, no events.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The input `u = K (x − M_x g) + M_u g` at state `x` with the current governor held: what
    /// the method assumes the plant runs between two steps. Moves nothing.
    fn feedback<'py>(&self, py: Python<'py>, x: PyArrayLike1<'py, f64, AllowTypeChange>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = x.as_array();
        let n = self.inner.program().plant.n;
        if x.len() != n {
            return Err(PyValueError::new_err(format!("the state has {} components; the plant has {n}", x.len())));
        }
        let mut out = vec![0.0; self.inner.program().plant.m];
        self.inner.feedback(&x.to_vec(), &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// The compiled control period (s): call `step` once every `dt`.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// The plant's state dimension n, input dimension m and output dimension p.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        let pl = &self.inner.program().plant;
        (pl.n, pl.m, pl.p)
    }

    /// The governor g_k in effect over the current step (g₀ before the first).
    #[getter]
    fn g<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.governor().to_vec())
    }

    /// The governor g_{k+1} the last step chose (the next step's g).
    #[getter]
    fn g_next<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.next_governor().to_vec())
    }

    /// The input of the last step.
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.input().to_vec())
    }

    /// Δ(x_k, g_k) of the last step, from the measured state (NaN before the first).
    #[getter]
    fn dsm(&self) -> f64 {
        if self.inner.status() == ergc::sim::StepStatus::Idle {
            f64::NAN
        } else {
            self.inner.dsm()
        }
    }

    /// What the last step did with the governor: `"idle"`, `"nominal"`, `"shortened"`,
    /// `"held"`, `"qp_failed"` or `"dsm_negative"`.
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status().name()
    }

    /// The safe step's λ of the last step (1: the whole proposal, 0: held).
    #[getter]
    fn step_fraction(&self) -> f64 {
        self.inner.record().lambda
    }

    /// The task slack of the last step (> 0: a task was relaxed, W0502).
    #[getter]
    fn slack(&self) -> f64 {
        self.inner.record().slack
    }

    /// The agent's clearance to each obstacle at the last step, `sd_j(C x_k) − inflation_j`,
    /// for any number of obstacles (on a large map computed when read, not at every step).
    #[getter]
    fn clearance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.clearance_all())
    }

    /// Which conjuncts' barriers were active at the last step (the `conjuncts`' order).
    #[getter]
    fn active(&self) -> Vec<bool> {
        self.inner.active().to_vec()
    }

    /// Each conjunct after the last step: `clause` (as written), `kind` (`"always"` or
    /// `"eventually"`), `status` (`"active"`, `"met"`, `"ended"`, `"released"`), `barrier`
    /// (b_i, NaN when not active) and `predicate` (h_i at the measured output).
    #[getter]
    fn conjuncts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for i in 0..self.inner.conjuncts() {
            let c = self.inner.conjunct(i);
            let d = PyDict::new(py);
            d.set_item("clause", &self.clauses[i])?;
            d.set_item("kind", if c.kind == ergc::compile::program::TaskKind::Always { "always" } else { "eventually" })?;
            d.set_item("status", c.status.name())?;
            d.set_item("barrier", c.barrier)?;
            d.set_item("predicate", c.predicate)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The events since the start (or `reset`), one dict per kind: `code` (E0501, W0502, …),
    /// `kind`, `first_time`, `last_time`, `count`, `worst`, `worst_time`, `detail`.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for e in self.inner.events() {
            let value = serde_json::to_value(e).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let d = to_py(py, &value)?.cast_into::<PyDict>()?;
            d.set_item("code", ergc::report::event_code(e.kind).to_string())?;
            list.append(d)?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> String {
        let pl = &self.inner.program().plant;
        format!("<ergc.Controller n={} m={} dt={} status={:?}>", pl.n, pl.m, self.inner.dt(), self.inner.status().name())
    }
}

/// Runs `work` on a worker thread with the GIL released, asking Python for pending signals
/// every [`SIGNAL_POLL`]; on a signal, sets `stop` (which `work` polls between its runs), waits
/// for `work` to return and raises the signal's exception (`KeyboardInterrupt` for Ctrl-C).
fn interruptible<T: Send>(py: Python<'_>, stop: &AtomicBool, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::channel();
            s.spawn(move || {
                let _ = tx.send(work());
            });
            let mut pending: Option<PyErr> = None;
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(v) => return pending.map_or(Ok(v), Err),
                    Err(RecvTimeoutError::Timeout) => {
                        if pending.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                stop.store(true, Ordering::Relaxed);
                                pending = Some(e);
                            }
                        }
                    }
                    Err(RecvTimeoutError::Disconnected) => {
                        return Err(pending.unwrap_or_else(|| PyRuntimeError::new_err("the worker thread stopped without a result")))
                    }
                }
            }
        })
    })
}

/// Refuses what the conversion to `float64` would silently lose: a masked array's mask (the
/// masked values would be read as numbers) and a complex array's imaginary part.
fn refuse_lossy(name: &str, values: &Bound<'_, PyAny>) -> PyResult<()> {
    let type_name = values.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    if type_name == "MaskedArray" {
        return Err(PyTypeError::new_err(format!(
            "{name} is a masked array: its mask would be dropped; pass x.filled(...) or x.compressed() (with t to match)"
        )));
    }
    if let Ok(kind) = values.getattr("dtype").and_then(|d| d.getattr("kind")).and_then(|k| k.extract::<String>()) {
        if kind == "c" {
            return Err(PyTypeError::new_err(format!(
                "{name} is complex: its imaginary part would be dropped; pass x.real if that is meant"
            )));
        }
    }
    Ok(())
}

fn float_values(name: &str, values: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    refuse_lossy(name, values)?;
    let a: PyArrayLike1<'_, f64, AllowTypeChange> =
        values.extract().map_err(|_| PyTypeError::new_err(format!("the values of {name:?} must be a 1-D array of numbers")))?;
    Ok(a.as_array().to_vec())
}

fn shard_of(shard: Option<&Bound<'_, PyAny>>) -> PyResult<Option<(usize, usize)>> {
    let Some(s) = shard else { return Ok(None) };
    if s.is_none() {
        return Ok(None);
    }
    if let Ok(text) = s.extract::<String>() {
        if text == "auto" {
            return match shard::slurm_shard(&|name| std::env::var(name).ok()) {
                Ok(s) => Ok(Some(s)),
                Err(d) => Err(PyValueError::new_err(format!("{}: {}", d.code, d.message))),
            };
        }
        return Err(PyValueError::new_err(format!("shard must be (i, n) or 'auto', not {text:?}")));
    }
    let (i, n): (usize, usize) =
        s.extract().map_err(|_| PyTypeError::new_err("shard must be a pair (i, n) of whole numbers, or 'auto'"))?;
    if n == 0 || i >= n {
        return Err(PyValueError::new_err(format!("shard ({i}, {n}): need 0 <= i < n")));
    }
    Ok(Some((i, n)))
}

/// The grid and options of a sweep call, checked.
struct SweepCall {
    grid: Grid,
    options: SweepOptions,
}

fn sweep_call(
    mission: &Mission,
    params: &Bound<'_, PyDict>,
    controller: &str,
    alphas: Option<&Bound<'_, PyAny>>,
    shard: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
) -> PyResult<SweepCall> {
    if !mission.overrides.is_empty() || mission.controller_override.is_some() {
        return Err(PyValueError::new_err(
            "a sweep runs the mission's source at each grid point: load it without params= and controller= and sweep those params instead",
        ));
    }
    let mut grid_params = Vec::new();
    for (k, v) in params.iter() {
        let name: String = k.extract().map_err(|_| PyTypeError::new_err("params keys must be str"))?;
        let values = float_values(&name, &v)?;
        grid_params.push(ParamGrid::list(&name, values).map_err(PyValueError::new_err)?);
    }
    if grid_params.is_empty() {
        return Err(PyValueError::new_err("params must name at least one param to sweep"));
    }
    let controllers: ControllerSet = controller
        .parse()
        .map_err(|_| PyValueError::new_err(format!("controller must be 'erg', 'hocbf' or 'both', not {controller:?}")))?;
    let alphas = match alphas {
        Some(a) if !a.is_none() => {
            let v = float_values("alphas", a)?;
            if v.is_empty() || v.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
                return Err(PyValueError::new_err("every alpha must be a finite number > 0"));
            }
            Some(v)
        }
        _ => None,
    };
    let grid = Grid { params: grid_params, controllers, alphas };
    if let Err(e) = pipeline::sweep::validate(&mission.loaded.mission, &grid) {
        return Err(PyValueError::new_err(e.to_string()));
    }
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    let options = SweepOptions { name: mission.loaded.mission.name.clone(), shard: shard_of(shard)?, threads };
    Ok(SweepCall { grid, options })
}

fn run_sweep(py: Python<'_>, mission: &Mission, call: &SweepCall) -> PyResult<pipeline::Sweep> {
    let stop = AtomicBool::new(false);
    let (source, checked): (&str, &Checked) = (&mission.loaded.source, &mission.loaded.mission);
    let result = interruptible(py, &stop, || {
        pipeline::sweep(source, checked, &call.grid, &call.options, &|_| {}, &|| stop.load(Ordering::Relaxed))
    })?;
    result.map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Runs `mission` over the grid of `params` (name → values; several names make a grid, the
/// first outermost), as `ergc sweep`; returns the columns of its `sweep.csv` as numpy arrays.
#[pyfunction]
#[pyo3(signature = (mission, params, *, controller = "both", alphas = None, shard = None, threads = None))]
fn sweep<'py>(
    py: Python<'py>,
    mission: &Mission,
    params: &Bound<'py, PyDict>,
    controller: &str,
    alphas: Option<&Bound<'py, PyAny>>,
    shard: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let call = sweep_call(mission, params, controller, alphas, shard, threads)?;
    let s = run_sweep(py, mission, &call)?;
    columns_to_py(py, columns::sweep_columns(&s))
}

/// [`sweep`], returning the text of its `sweep.csv` (for a shard: with the shard line that
/// `merge_sweeps` and `ergc sweep merge` check).
#[pyfunction]
#[pyo3(signature = (mission, params, *, controller = "both", alphas = None, shard = None, threads = None))]
fn sweep_csv<'py>(
    py: Python<'py>,
    mission: &Mission,
    params: &Bound<'py, PyDict>,
    controller: &str,
    alphas: Option<&Bound<'py, PyAny>>,
    shard: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
) -> PyResult<String> {
    let call = sweep_call(mission, params, controller, alphas, shard, threads)?;
    let s = run_sweep(py, mission, &call)?;
    Ok(ergc::report::csv::sweep_csv(&s))
}

/// Runs the compiled controller against `copies` perturbed copies of its plant, as
/// `ergc simulate --perturb` (docs/method.md#perturbed-runs): returns the counts `safe`,
/// `satisfied` and `verified`, the worst margins as `(value, copy)` pairs (`None` when no copy
/// has the figure) and `csv`, the text of `perturb.csv`.
#[pyfunction]
#[pyo3(signature = (mission, copies, *, seed = 0, start = 0.05, gain = 0.1, dt_factors = None, input = 0.1, hold = 0.5, shard = None, threads = None))]
#[allow(clippy::too_many_arguments)]
fn perturb<'py>(
    py: Python<'py>,
    mission: &Mission,
    copies: usize,
    seed: u64,
    start: f64,
    gain: f64,
    dt_factors: Option<&Bound<'py, PyAny>>,
    input: f64,
    hold: f64,
    shard: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use ergc::pipeline::perturb::{PerturbOptions, Perturbation, Worst};
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    let dt_factors = match dt_factors {
        Some(f) if !f.is_none() => float_values("dt_factors", f)?,
        _ => Perturbation::default().dt_factors,
    };
    let perturbation = Perturbation { start, gain, dt_factors, input, hold };
    let options = PerturbOptions { copies, seed, perturbation, shard: shard_of(shard)?, threads };
    let stop = AtomicBool::new(false);
    let loaded = &mission.loaded;
    let result = interruptible(py, &stop, || pipeline::perturb::perturb(loaded, &options, &|_| {}, &|| stop.load(Ordering::Relaxed)))?;
    let checked = result.map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("copies", checked.copies.len())?;
    out.set_item("safe", checked.safe())?;
    out.set_item("satisfied", checked.satisfied())?;
    out.set_item("verified", checked.verified())?;
    let pair = |w: Option<Worst>| w.map(|w| (w.value, w.copy));
    out.set_item("worst_robustness", pair(checked.worst_robustness()))?;
    out.set_item("worst_dsm", pair(checked.worst_dsm()))?;
    out.set_item("worst_clearance", pair(checked.worst_clearance()))?;
    out.set_item("most_slack", pair(checked.most_slack()))?;
    out.set_item("csv", checked.csv())?;
    Ok(out)
}

/// Joins the `sweep.csv` texts of a sweep's shards (any order) into the whole sweep's, as
/// `ergc sweep merge`; a missing, repeated or foreign shard raises `CheckError` (E07xx).
#[pyfunction]
fn merge_sweeps(py: Python<'_>, shards: Vec<String>) -> PyResult<String> {
    let mut files = Files::default();
    let ids: Vec<ergc::span::FileId> = shards.iter().enumerate().map(|(i, t)| files.add(format!("<shard {i}>"), t.clone())).collect();
    let list: Vec<shard::ShardFile> = ids.iter().zip(&shards).map(|(&file, text)| shard::ShardFile { file, text }).collect();
    shard::merge(&list).map_err(|d| check_error(py, &files, &d))
}

/// Tunes the mission's gains (DiffTune, as `ergc tune`): the columns of `tune.csv` as arrays,
/// plus `names`, `theta` (iterations × gains), `loss`, `stopped` and `warnings` (`CODE: message`).
/// A gradient that fails the check at the start raises `CheckError` (E0429) unless
/// `force_gradient=True`, which tunes anyway with W0429 among the warnings. A step is taken only
/// when it lowers the true loss (a line search, docs/method.md#tuning); `line_search=False` is
/// plain normalised gradient descent (`ergc tune --no-line-search`).
#[pyfunction]
#[pyo3(signature = (mission, *, iterations = None, step = None, force_gradient = false, line_search = true))]
fn tune<'py>(
    py: Python<'py>,
    mission: &Mission,
    iterations: Option<usize>,
    step: Option<f64>,
    force_gradient: bool,
    line_search: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut options = pipeline::tune_options(&mission.loaded.mission, iterations, step);
    options.force_gradient = force_gradient;
    options.line_search = line_search;
    let stop = AtomicBool::new(false);
    let loaded = &mission.loaded;
    let result = interruptible(py, &stop, || pipeline::tune(loaded, &options, &mut |_| {}, &|| stop.load(Ordering::Relaxed)))?;
    let tuned = result.map_err(|d| check_error(py, &mission.files, &d))?;
    let r = &tuned.result;
    let out = PyDict::new(py);
    out.set_item("names", PyList::new(py, &r.names)?)?;
    let theta: Vec<Vec<f64>> = r.iterations.iter().map(|i| i.theta.clone()).collect();
    let theta = if theta.is_empty() {
        PyArray2::<f64>::zeros(py, [0, r.names.len()], false)
    } else {
        PyArray2::from_vec2(py, &theta).map_err(|e| PyRuntimeError::new_err(e.to_string()))?
    };
    out.set_item("theta", theta)?;
    out.set_item("loss", PyArray1::from_vec(py, r.iterations.iter().map(|i| i.loss).collect()))?;
    out.set_item("stopped", r.stopped.as_ref().map(|s| s.diagnostic().message))?;
    let warnings: Vec<String> = tuned.warnings().iter().map(|d| format!("{}: {}", d.code, d.message)).collect();
    out.set_item("warnings", PyList::new(py, warnings)?)?;
    out.set_item("columns", columns_to_py(py, ergc::tune::table::tune_columns(r))?)?;
    Ok(out)
}

/// A monitor mission for a bare formula over the given signals ([`pipeline::monitor::formula_mission`],
/// as `ergc monitor --formula`): the monitor's whole language, past-time operators included.
fn formula_mission(py: Python<'_>, formula: &str, names: &[String]) -> PyResult<(Checked, Files)> {
    let mut files = Files::default();
    let id = files.add("<formula>", formula.to_string());
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    match pipeline::monitor::formula_mission(id, formula, &names) {
        Ok((m, _warnings)) => Ok((m, files)),
        Err(d) => Err(check_error(py, &files, &d)),
    }
}

/// A shape as the mission language writes it (`circle((x, y), r)`, `ball(…)`, `box(…)`,
/// `polygon(…)`), every number in Rust's shortest round-trip form, so it reads back exactly.
fn shape_source(shape: &ergc::geometry::Shape) -> String {
    use ergc::geometry::Shape;
    let point = |p: &[f64]| format!("({})", p.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "));
    match shape {
        Shape::Ball { center, radius } => format!("{}({}, {radius})", if center.len() == 2 { "circle" } else { "ball" }, point(center)),
        Shape::Box { lo, hi } => format!("box({}, {})", point(lo), point(hi)),
        Shape::Polygon { vertices } => format!("polygon({})", vertices.iter().map(|v| point(v)).collect::<Vec<_>>().join(", ")),
    }
}

/// A monitor mission for `formula` over `names` with regions (`robustness(..., regions=…)`):
/// `regions` is an `ergc.Mission`, whose regions and obstacles are used, or a mapping from a
/// name to a shape in the mission language (`{"goal": "circle((4, 1), 0.5)"}`). The text checked
/// is `signal …`, one `region` (or `obstacle`) item per region, then `spec FORMULA`: the
/// position of `in(R)` is the signals `x`, `y` (and `z`), as in a mission file.
fn region_mission(py: Python<'_>, formula: &str, names: &[String], regions: &Bound<'_, PyAny>) -> PyResult<Checked> {
    let mut items: Vec<String> = Vec::new();
    if let Ok(m) = regions.cast::<Mission>() {
        for r in &m.get().loaded.mission.regions {
            items.push(format!("{} {} = {}", if r.obstacle { "obstacle" } else { "region" }, r.name, shape_source(&r.shape)));
        }
    } else if let Ok(d) = regions.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let name: String = k.extract().map_err(|_| PyTypeError::new_err("regions keys must be str"))?;
            let shape: String = v.extract().map_err(|_| {
                PyTypeError::new_err(format!("regions[{name:?}] must be a shape in the mission language, e.g. \"circle((4, 1), 0.5)\""))
            })?;
            items.push(format!("region {name} = {shape}"));
        }
    } else {
        return Err(PyTypeError::new_err("regions must be an ergc.Mission or a dict of name -> shape (\"circle((4, 1), 0.5)\")"));
    }
    let text = format!("signal {}\n{}\nspec {formula}\n", names.join(", "), items.join("\n"));
    let mut files = Files::default();
    let id = files.add("<formula with regions>", text.clone());
    let fe = pipeline::front_end(id, &text, &ergc::check::CheckOptions::default());
    match fe.mission {
        Some(m) if !fe.diagnostics.iter().any(|d| d.severity == ergc::diagnostics::Severity::Error) => Ok(m),
        _ => Err(check_error(py, &files, &fe.diagnostics)),
    }
}

fn parse_semantics(name: &str) -> PyResult<Semantics> {
    match name {
        "ergc" => Ok(Semantics::Ergc),
        "rtamt" => Ok(Semantics::Rtamt),
        _ => Err(PyValueError::new_err(format!("semantics must be 'ergc' or 'rtamt', not {name:?}"))),
    }
}

/// The robustness of `spec` (an STL formula over the keys of `signals`, or a mission, whose
/// spec is read on its signals) on the trace `t`, `signals`: at t[0], or at every sample with
/// `signal=True`. Arrays must be 1-D, of one length, finite, with `t` strictly increasing;
/// anything else raises ValueError (never a number). `semantics` is `"ergc"` or `"rtamt"`
/// (docs/semantics.md, `ergc monitor --semantics`).
#[pyfunction]
#[pyo3(signature = (spec, t, signals, *, signal = false, semantics = "ergc", regions = None))]
fn robustness<'py>(
    py: Python<'py>,
    spec: &Bound<'py, PyAny>,
    t: &Bound<'py, PyAny>,
    signals: &Bound<'py, PyDict>,
    signal: bool,
    semantics: &str,
    regions: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let semantics = parse_semantics(semantics)?;
    refuse_lossy("t", t)?;
    let t: PyArrayLike1<'py, f64, AllowTypeChange> = t.extract().map_err(|_| PyTypeError::new_err("t must be a 1-D array of numbers"))?;
    let mut arrays: Vec<(String, PyArrayLike1<'py, f64, AllowTypeChange>)> = Vec::new();
    for (k, v) in signals.iter() {
        let name: String = k.extract().map_err(|_| PyTypeError::new_err("signals keys must be str"))?;
        refuse_lossy(&format!("signals[{name:?}]"), &v)?;
        let a: PyArrayLike1<'py, f64, AllowTypeChange> =
            v.extract().map_err(|_| PyTypeError::new_err(format!("signals[{name:?}] must be a 1-D array of numbers")))?;
        arrays.push((name, a));
    }
    if let Ok(m) = spec.cast::<Mission>() {
        if regions.is_some() {
            return Err(PyTypeError::new_err("a mission's spec reads the mission's own regions; pass regions only with a formula"));
        }
        return evaluate_on(py, &m.get().loaded.mission, &t, &arrays, signal, semantics);
    }
    let formula: String = spec.extract().map_err(|_| PyTypeError::new_err("spec must be an STL formula (str) or an ergc.Mission"))?;
    let names: Vec<String> = arrays.iter().map(|(n, _)| n.clone()).collect();
    let checked = match regions {
        None => formula_mission(py, &formula, &names)?.0,
        Some(r) => region_mission(py, &formula, &names, r)?,
    };
    evaluate_on(py, &checked, &t, &arrays, signal, semantics)
}

/// From this many samples on, `robustness` evaluates without the GIL (about 10 ms of work for a
/// small formula: below it, the copy that releasing needs would cost about as much).
const DETACH_SAMPLES: usize = 1 << 16;

fn evaluate_on<'py>(
    py: Python<'py>,
    mission: &Checked,
    t: &PyArrayLike1<'py, f64, AllowTypeChange>,
    arrays: &[(String, PyArrayLike1<'py, f64, AllowTypeChange>)],
    signal: bool,
    semantics: Semantics,
) -> PyResult<Bound<'py, PyAny>> {
    // Contiguous arrays are read in place; a strided view is copied once.
    let owned_times;
    let times: &[f64] = match t.as_slice() {
        Ok(s) => s,
        Err(_) => {
            owned_times = t.as_array().to_vec();
            &owned_times
        }
    };
    if times.is_empty() {
        return Err(PyValueError::new_err("t is empty: a trace needs at least one sample"));
    }
    if let Some(k) = times.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("t[{k}] = {} is not finite", times[k])));
    }
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(PyValueError::new_err(format!(
            "t must increase strictly: t[{}] = {} after t[{k}] = {}",
            k + 1,
            times[k + 1],
            times[k]
        )));
    }
    let mut copies: Vec<Vec<f64>> = Vec::new();
    let mut picked: Vec<(&str, Option<&[f64]>, usize)> = Vec::with_capacity(mission.signals.len());
    for s in &mission.signals {
        let names = std::iter::once(s.name.as_str()).chain(pipeline::monitor::aliases(mission, &s.name).iter().copied());
        let found = names.clone().find_map(|n| arrays.iter().find(|(k, _)| k == n));
        let Some((key, a)) = found else {
            let wanted: Vec<&str> = names.collect();
            return Err(PyValueError::new_err(format!("signals has no column {:?} (the spec reads {})", s.name, wanted.join(" or "))));
        };
        match a.as_slice() {
            Ok(col) => picked.push((key.as_str(), Some(col), 0)),
            Err(_) => {
                copies.push(a.as_array().to_vec());
                picked.push((key.as_str(), None, copies.len() - 1));
            }
        }
    }
    let mut columns: Vec<&[f64]> = Vec::with_capacity(picked.len());
    for (key, col, copy) in picked {
        let col = col.unwrap_or_else(|| &copies[copy]);
        if col.len() != times.len() {
            return Err(PyValueError::new_err(format!("signals[{key:?}] has {} samples, t has {}", col.len(), times.len())));
        }
        if let Some(k) = col.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!("signals[{key:?}][{k}] = {} is not finite: robustness is undefined on it", col[k])));
        }
        columns.push(col);
    }
    let options = EvalOptions { signals: if signal { vec![mission.spec] } else { vec![] }, semantics };
    let evaluate = |times: &[f64], columns: &[&[f64]]| {
        let view = TraceView { times, columns, position: mission.position.as_deref() };
        monitor::evaluate_view(&mission.formulas, &mission.regions, view, mission.spec, &options, &mut Workspace::new())
    };
    // A long trace is evaluated without the GIL (docs/python.md), on copies: another thread may
    // write to the arrays meanwhile. A short one is read in place, under the GIL.
    let ev = if times.len() >= DETACH_SAMPLES {
        let owned_times = times.to_vec();
        let owned: Vec<Vec<f64>> = columns.iter().map(|c| c.to_vec()).collect();
        py.detach(|| {
            let columns: Vec<&[f64]> = owned.iter().map(Vec::as_slice).collect();
            evaluate(&owned_times, &columns)
        })
    } else {
        evaluate(times, &columns)
    }
    .map_err(|e| PyValueError::new_err(format!("cannot evaluate the spec on this trace: {e}")))?;
    if signal {
        let s = ev.signals.into_iter().next().ok_or_else(|| PyRuntimeError::new_err("no robustness signal"))?;
        Ok(PyArray1::from_vec(py, s.robustness).into_any())
    } else {
        Ok(ev.robustness.into_pyobject(py)?.into_any())
    }
}

/// The streaming monitor ([`monitor::Monitor`], docs/semantics.md#online-monitoring): samples
/// pushed one at a time or in numpy batches; each call returns the verdicts that became final
/// (delayed exact robustness, equal to the offline `robustness` on every trace that extends the
/// samples so far); `bounds()` gives the interval the pending values lie in; memory is bounded
/// by the formula's windows, not by the trace's length.
#[pyclass(module = "ergc")]
struct Monitor {
    inner: monitor::Monitor,
    /// The source text of each output (the root first).
    texts: Vec<String>,
    /// For each of the monitor's signals, the keyword names it may be given by.
    names: Vec<Vec<String>>,
    finals: Vec<Final>,
    /// The spec's verdict at the first sample, once final (what `finish()` returns).
    first: Option<(f64, bool)>,
}

/// Final verdicts as a dict of numpy columns.
fn finals_to_py<'py>(py: Python<'py>, finals: &[Final]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("output", PyArray1::from_iter(py, finals.iter().map(|f| f.output as i64)))?;
    out.set_item("sample", PyArray1::from_iter(py, finals.iter().map(|f| f.sample as i64)))?;
    out.set_item("t", PyArray1::from_iter(py, finals.iter().map(|f| f.time)))?;
    out.set_item("robustness", PyArray1::from_iter(py, finals.iter().map(|f| f.verdict.robustness)))?;
    out.set_item("satisfied", PyArray1::from_iter(py, finals.iter().map(|f| f.verdict.satisfied)))?;
    Ok(out)
}

fn sample_error(signals: &[String], e: &SampleError, at: Option<usize>) -> PyErr {
    let what = match e {
        SampleError::NonFiniteValue { signal, value } => {
            let name = signals.get(*signal).map_or("?", String::as_str);
            format!("{name} = {value} is not finite: robustness is undefined on it")
        }
        _ => e.to_string(),
    };
    match at {
        Some(k) => PyValueError::new_err(format!("sample {k} of the batch: {what} (the samples before it were taken)")),
        None => PyValueError::new_err(what),
    }
}

impl Monitor {
    /// Takes the verdicts that became final, keeping the spec's verdict at the first sample.
    fn take_finals(&mut self) {
        self.inner.take_finalized(&mut self.finals);
        if let Some(f) = self.finals.iter().find(|f| f.output == 0 && f.sample == 0) {
            self.first = Some((f.verdict.robustness, f.verdict.satisfied));
        }
    }
}

#[pymethods]
impl Monitor {
    /// `Monitor(spec, signals=None, *, semantics="ergc", subformulas=False)`: `spec` is an STL
    /// formula over `signals` (their order is the order `update` reads them in) or an
    /// `ergc.Mission`, whose spec is monitored on its signals. With `subformulas=True` every
    /// sub-formula's verdicts are emitted too (`outputs` names them).
    #[new]
    #[pyo3(signature = (spec, signals = None, *, semantics = "ergc", subformulas = false))]
    fn new(py: Python<'_>, spec: &Bound<'_, PyAny>, signals: Option<Vec<String>>, semantics: &str, subformulas: bool) -> PyResult<Self> {
        let semantics = parse_semantics(semantics)?;
        let (mission, text) = if let Ok(m) = spec.cast::<Mission>() {
            if signals.is_some() {
                return Err(PyTypeError::new_err("signals are given by the mission; pass signals only with a formula"));
            }
            let m = m.get();
            (m.loaded.mission.clone(), m.loaded.source.clone())
        } else {
            let formula: String =
                spec.extract().map_err(|_| PyTypeError::new_err("spec must be an STL formula (str) or an ergc.Mission"))?;
            let signals = signals.ok_or_else(|| PyTypeError::new_err("a formula needs its signals: Monitor(formula, [\"x\", …])"))?;
            let (checked, _) = formula_mission(py, &formula, &signals)?;
            (checked, formula)
        };
        let mut outputs = Vec::new();
        if subformulas {
            // Every node the root reads, in arena order (children before parents).
            let mut live = vec![false; mission.formulas.nodes.len()];
            live[mission.spec] = true;
            for id in (0..=mission.spec).rev() {
                if live[id] {
                    for c in mission.formulas.node(id).op.children() {
                        live[c] = true;
                    }
                }
            }
            outputs = (0..mission.spec).filter(|&id| live[id]).collect();
        }
        let options = MonitorOptions { semantics, subformulas: outputs };
        let inner = monitor::Monitor::from_mission(&mission, &options)
            .map_err(|e| PyValueError::new_err(format!("cannot monitor this formula: {e:?}")))?;
        let texts = inner
            .outputs()
            .iter()
            .map(|&id| {
                let span = mission.formulas.node(id).span;
                text.get(span.start as usize..span.end as usize).unwrap_or("").to_string()
            })
            .collect();
        let names = mission
            .signals
            .iter()
            .map(|s| {
                std::iter::once(s.name.clone()).chain(pipeline::monitor::aliases(&mission, &s.name).iter().map(|a| a.to_string())).collect()
            })
            .collect();
        Ok(Monitor { inner, texts, names, finals: Vec::new(), first: None })
    }

    /// The signals, in the order `update` reads them.
    #[getter]
    fn signals(&self) -> Vec<String> {
        self.inner.signals().to_vec()
    }

    /// The source text of each output: `outputs[0]` is the formula, then its sub-formulas.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.texts.clone()
    }

    /// The number of samples given so far.
    #[getter]
    fn samples(&self) -> usize {
        self.inner.samples()
    }

    /// Whether `finish()` was called.
    #[getter]
    fn finished(&self) -> bool {
        self.inner.is_finished()
    }

    /// `update(t, x=…, y=…)`: one sample (t a number, values numbers) or a batch (t a 1-D
    /// array, values arrays of its length); every signal must be given, by name. Returns the
    /// verdicts that became final: a dict of arrays `output`, `sample`, `t`, `robustness`,
    /// `satisfied`. A refused sample (time not increasing, a NaN, a missing signal) raises
    /// ValueError and leaves the monitor as it was before that sample.
    #[pyo3(signature = (t, **values))]
    fn update<'py>(&mut self, py: Python<'py>, t: &Bound<'py, PyAny>, values: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
        let signals = self.inner.signals().to_vec();
        let mut given: Vec<Option<Bound<'py, PyAny>>> = vec![None; signals.len()];
        if let Some(values) = values {
            for (k, v) in values.iter() {
                let key: String = k.extract()?;
                let Some(i) = self.names.iter().position(|n| n.contains(&key)) else {
                    return Err(PyValueError::new_err(format!("the monitor has no signal {key:?} (its signals: {})", signals.join(", "))));
                };
                if given[i].is_some() {
                    return Err(PyValueError::new_err(format!("signal {:?} given twice", signals[i])));
                }
                given[i] = Some(v);
            }
        }
        if let Some(i) = given.iter().position(Option::is_none) {
            return Err(PyValueError::new_err(format!("no value for signal {:?}", signals[i])));
        }
        let given: Vec<Bound<'py, PyAny>> = given.into_iter().flatten().collect();
        if let Ok(time) = t.extract::<f64>() {
            let mut row = Vec::with_capacity(given.len());
            for (v, name) in given.iter().zip(&signals) {
                row.push(v.extract::<f64>().map_err(|_| PyTypeError::new_err(format!("{name} must be a number when t is one")))?);
            }
            self.inner.update(time, &row).map_err(|e| sample_error(&signals, &e, None))?;
        } else {
            let times = float_values("t", t)?;
            let mut columns = Vec::with_capacity(given.len());
            for (v, name) in given.iter().zip(&signals) {
                let column = float_values(name, v)?;
                if column.len() != times.len() {
                    return Err(PyValueError::new_err(format!("{name} has {} samples, t has {}", column.len(), times.len())));
                }
                columns.push(column);
            }
            let columns: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
            let inner = &mut self.inner;
            let result = py.detach(|| inner.update_batch(&times, &columns));
            if let Err((k, e)) = result {
                return Err(sample_error(&signals, &e, Some(k)));
            }
        }
        self.take_finals();
        finals_to_py(py, &self.finals)
    }

    /// Ends the trace (the windows reaching past the last sample are cut there, the offline
    /// end-of-trace rule) and returns the whole result: `robustness` and `satisfied`, the spec's
    /// verdict at the first sample (what `ergc.robustness` gives on the whole trace; NaN and
    /// None without samples), `samples`, and `verdicts`, the verdicts that became final now (a
    /// dict of arrays as `update` returns).
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.inner.finish();
        self.take_finals();
        let out = PyDict::new(py);
        out.set_item("robustness", self.first.map_or(f64::NAN, |f| f.0))?;
        out.set_item("satisfied", self.first.map(|f| f.1))?;
        out.set_item("samples", self.inner.samples())?;
        out.set_item("verdicts", finals_to_py(py, &self.finals)?)?;
        Ok(out)
    }

    /// Forgets every sample: the monitor is as new.
    fn reset(&mut self) {
        self.inner.reset();
        self.finals.clear();
        self.first = None;
    }

    /// What is known of output `output`'s values not final yet: arrays `sample`, `t`, `lower`,
    /// `upper` (the robustness lies in [lower, upper] whatever samples come).
    #[pyo3(signature = (output = 0))]
    fn bounds<'py>(&self, py: Python<'py>, output: usize) -> PyResult<Bound<'py, PyDict>> {
        if output >= self.texts.len() {
            return Err(PyValueError::new_err(format!("output {output} does not exist: the monitor has {} outputs", self.texts.len())));
        }
        let b = self.inner.bounds(output);
        let out = PyDict::new(py);
        out.set_item("sample", PyArray1::from_iter(py, b.iter().map(|b| b.sample as i64)))?;
        out.set_item("t", PyArray1::from_iter(py, b.iter().map(|b| b.time)))?;
        out.set_item("lower", PyArray1::from_iter(py, b.iter().map(|b| b.lower.robustness)))?;
        out.set_item("upper", PyArray1::from_iter(py, b.iter().map(|b| b.upper.robustness)))?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("ergc.Monitor({:?}, signals={:?}, samples={})", self.texts[0], self.inner.signals(), self.inner.samples())
    }
}

/// The Python module `ergc`.
#[pymodule]
#[pyo3(name = "ergc")]
fn ergc_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CheckError", m.py().get_type::<CheckError>())?;
    m.add_class::<Mission>()?;
    m.add_class::<Run>()?;
    m.add_class::<Plan>()?;
    m.add_class::<Monitor>()?;
    m.add_class::<PyController>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(_rebuild, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(robustness, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_csv, m)?)?;
    m.add_function(wrap_pyfunction!(merge_sweeps, m)?)?;
    m.add_function(wrap_pyfunction!(perturb, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    // The wheel's package `ergc` re-exports `__all__` of this module (`_rebuild` included, for
    // unpickling).
    let all = [
        "__version__",
        "CheckError",
        "Mission",
        "Run",
        "Plan",
        "Monitor",
        "Controller",
        "load",
        "loads",
        "_rebuild",
        "simulate",
        "robustness",
        "sweep",
        "sweep_csv",
        "merge_sweeps",
        "perturb",
        "tune",
    ];
    m.add("__all__", PyList::new(m.py(), all)?)?;
    Ok(())
}
