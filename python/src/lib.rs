//! `loopy`, the Python module: a thin layer over `ring_emulator::api`.
//! Keywords become `loopy`'s flags (see [`args`]), results come back as
//! the summary dict and numpy arrays moved out of `Vec<f64>` (no copy per
//! element), and the GIL is released while a ring runs.
#![deny(unsafe_code)]

mod args;

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ring_emulator::api::{self, ApiError, ErrorKind, Stepper};
use ring_emulator::jobs::run::TraceColumns;
use ring_emulator::jobs::Stop;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use args::{overrides, Argv, Keyword, RING_KEYWORDS, RUN_KEYWORDS};

/// The Python exception of `e`, with the command line's message.
fn py_err(e: ApiError) -> PyErr {
    let msg = e.message();
    match e.kind() {
        ErrorKind::Value => PyValueError::new_err(msg),
        ErrorKind::Os => PyOSError::new_err(msg),
        ErrorKind::Runtime => PyRuntimeError::new_err(msg),
    }
}

/// `json.loads(text)`.
fn parse_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A `rows x cells` array, moved out of `data`.
fn matrix(py: Python<'_>, data: Vec<f64>, cells: usize) -> PyResult<Py<PyAny>> {
    let rows = data.len().checked_div(cells).unwrap_or(0);
    let a = Array2::from_shape_vec((rows, cells), data)
        .map_err(|e| PyRuntimeError::new_err(format!("trace columns: {e}")))?;
    Ok(PyArray2::from_owned_array(py, a).into_any().unbind())
}

/// The flags of the positional arguments `loopy.run` and `loopy.Ring`
/// share, and of the keywords in `options` (`func` names the caller in a
/// `TypeError`).
fn ring_argv(
    func: &str,
    cells: Option<&Bound<'_, PyAny>>,
    preset: Option<&Bound<'_, PyAny>>,
    mode: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
    tables: &[&[Keyword]],
) -> PyResult<Argv> {
    let mut a = Argv::default();
    a.int("--cells", cells)?;
    a.text("--preset", preset)?;
    // The default is fast (the CLI's is fidelity): what scripts want.
    a.text_or("--mode", mode, "fast")?;
    a.keywords(func, options, tables)?;
    Ok(a)
}

/// `work()` on its own thread while this one waits with the GIL released,
/// waking every [`SIGNAL_POLL`] to let Python handle its signals: Ctrl-C
/// asks `stop` to end the work, waits for it to give up and raises
/// `KeyboardInterrupt`.
fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &Stop,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|s| {
        let (tx, mut rx) = mpsc::channel();
        s.spawn(move || tx.send(work()));
        loop {
            // The receiver is Send, not Sync: it goes into the wait and back.
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(SIGNAL_POLL);
                (rx, got)
            });
            rx = back;
            match got {
                Ok(done) => return Ok(done),
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        stop.request(SIGINT);
                        // The job polls `stop` each tick; its result is moot.
                        let _ = py.detach(move || rx.recv().is_ok());
                        return Err(e);
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "the ring's thread ended without a result",
                    ))
                }
            }
        }
    })
}

/// How often a waiting call lets Python handle Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(100);

/// The number a stop by Ctrl-C carries (SIGINT).
const SIGINT: u8 = 2;

/// The result of [`run`]: the summary and the trace as arrays.
#[pyclass(module = "loopy", frozen)]
struct RunResult {
    /// The summary, the dict `summary.json` holds.
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// `summary.json`'s text, as the CLI writes it.
    #[pyo3(get)]
    summary_json: String,
    /// Robot time of each trace row, s (rows).
    #[pyo3(get)]
    t: Py<PyAny>,
    /// World x of each cell, m (rows x cells).
    #[pyo3(get)]
    x: Py<PyAny>,
    /// World y of each cell, m (rows x cells).
    #[pyo3(get)]
    y: Py<PyAny>,
    /// Joint angle of each cell, rad (rows x cells).
    #[pyo3(get)]
    theta: Py<PyAny>,
    /// q_act per row and cell, or None unless `morphogens=True`.
    #[pyo3(get)]
    activator: Py<PyAny>,
    /// q_inh per row and cell, or None unless `morphogens=True`.
    #[pyo3(get)]
    inhibitor: Py<PyAny>,
    /// q_pas per row and cell, or None unless `morphogens=True`.
    #[pyo3(get)]
    morphogen: Py<PyAny>,
    /// A world's trace columns after the cells, by name (contacts, forces,
    /// penetration, obstacle poses), one value per row; empty without a
    /// world that acts on the body.
    #[pyo3(get)]
    contacts: Py<PyAny>,
}

#[pymethods]
impl RunResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let rows = self.t.bind(py).len()?;
        Ok(format!("<loopy.RunResult: {rows} trace rows>"))
    }
}

fn run_result(py: Python<'_>, summary_json: String, tr: TraceColumns) -> PyResult<RunResult> {
    let cells = tr.cells;
    let [act, inh, pas] = match tr.morphogens {
        Some([a, i, p]) => [
            matrix(py, a, cells)?,
            matrix(py, i, cells)?,
            matrix(py, p, cells)?,
        ],
        None => [py.None(), py.None(), py.None()],
    };
    let contacts = PyDict::new(py);
    let width = tr.sample_columns.len();
    for (k, name) in tr.sample_columns.iter().enumerate() {
        let column: Vec<f64> = tr
            .sample_values
            .iter()
            .skip(k)
            .step_by(width)
            .copied()
            .collect();
        contacts.set_item(name, PyArray1::from_vec(py, column))?;
    }
    Ok(RunResult {
        contacts: contacts.into_any().unbind(),
        summary: parse_json(py, &summary_json)?.unbind(),
        summary_json,
        t: PyArray1::from_vec(py, tr.t).into_any().unbind(),
        x: matrix(py, tr.x, cells)?,
        y: matrix(py, tr.y, cells)?,
        theta: matrix(py, tr.theta, cells)?,
        activator: act,
        inhibitor: inh,
        morphogen: pas,
    })
}

/// Runs the ring as `loopy run` does (see the stub file for each keyword).
/// Ctrl-C stops it: `KeyboardInterrupt`, and no file under `out`.
#[pyfunction]
#[pyo3(signature = (cells=None, preset=None, seconds=None, mode=None, *, morphogens=false, **options))]
fn run(
    py: Python<'_>,
    cells: Option<&Bound<'_, PyAny>>,
    preset: Option<&Bound<'_, PyAny>>,
    seconds: Option<&Bound<'_, PyAny>>,
    mode: Option<&Bound<'_, PyAny>>,
    morphogens: bool,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<RunResult> {
    let tables = [RING_KEYWORDS, RUN_KEYWORDS];
    let mut a = ring_argv("run", cells, preset, mode, options, &tables)?;
    a.real("--seconds", seconds)?;
    let write = options
        .map(|o| o.get_item("out").map(|v| v.is_some_and(|v| !v.is_none())))
        .transpose()?
        .unwrap_or(false);
    let (spec, dir) = api::run_request(&a.0).map_err(py_err)?;
    let stop = spec.guard.stop.clone();
    let out = write.then_some(dir.as_path());
    let result = interruptible(py, &stop, || api::run(&spec, out, morphogens))?.map_err(py_err)?;
    run_result(py, result.summary_json, result.trace)
}

/// A ring you step yourself, built as `loopy run` builds it.
#[pyclass(module = "loopy")]
struct Ring {
    inner: Stepper,
}

#[pymethods]
impl Ring {
    #[new]
    #[pyo3(signature = (cells=None, preset=None, mode=None, **options))]
    fn new(
        cells: Option<&Bound<'_, PyAny>>,
        preset: Option<&Bound<'_, PyAny>>,
        mode: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Ring> {
        let a = ring_argv("Ring", cells, preset, mode, options, &[RING_KEYWORDS])?;
        let (spec, _) = api::run_request(&a.0).map_err(py_err)?;
        Ok(Ring {
            inner: Stepper::new(spec).map_err(py_err)?,
        })
    }

    /// Advances `n` ticks; Ctrl-C stops between ticks (`KeyboardInterrupt`,
    /// the ring left at the tick it reached).
    #[pyo3(signature = (n=1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.inner.check_step(n).map_err(py_err)?;
        let mut left = n;
        while left > 0 {
            let inner = &mut self.inner;
            left -= py
                .detach(|| inner.step_for(left, SIGNAL_POLL))
                .map_err(py_err)?;
            if left > 0 {
                py.check_signals()?;
            }
        }
        Ok(())
    }

    /// Number of cells.
    #[getter]
    fn cells(&self) -> usize {
        self.inner.ring().len()
    }

    /// Robot seconds per tick.
    #[getter]
    fn dt(&self) -> f64 {
        f64::from(self.inner.ring().config().params.dt)
    }

    /// Ticks run so far.
    #[getter]
    fn ticks(&self) -> u64 {
        self.inner.ring().ticks()
    }

    /// Robot time now, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.ring().time_s()
    }

    /// The cells' state now, copied: activator, inhibitor, morphogen (q_pas)
    /// and angles (rad), one value per cell each.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let ring = self.inner.ring();
        let m: Vec<_> = (0..ring.len()).map(|i| ring.morphogens(i)).collect();
        let col = |f: fn(&cell_firmware::Morphogens) -> f32| -> Vec<f64> {
            m.iter().map(|x| f64::from(f(x))).collect()
        };
        let d = PyDict::new(py);
        d.set_item("activator", PyArray1::from_vec(py, col(|x| x.act)))?;
        d.set_item("inhibitor", PyArray1::from_vec(py, col(|x| x.inh)))?;
        d.set_item("morphogen", PyArray1::from_vec(py, col(|x| x.pas)))?;
        let angles = ring.body().joint_angles().to_vec();
        d.set_item("angles", PyArray1::from_vec(py, angles))?;
        Ok(d)
    }

    /// World positions of the cells now, m (cells x 2), copied.
    #[getter]
    fn positions(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let pts = self.inner.ring().body().positions();
        let flat: Vec<f64> = pts.iter().flat_map(|p| [p.x, p.y]).collect();
        matrix(py, flat, 2)
    }

    /// Changes parameters from the next tick on, e.g. `set_params(beta=300)`.
    #[pyo3(signature = (**params))]
    fn set_params(&mut self, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let o = overrides(params.map(|d| d.as_any()))?;
        self.inner.set_params(&o).map_err(py_err)
    }

    /// Turns cell `cell`'s servo torque off (the paper's actuator failure).
    fn fail(&mut self, cell: usize) -> PyResult<()> {
        self.inner.fail(cell).map_err(py_err)
    }

    /// Schedules a fault, `KIND:TARGET@SECONDS[+DURATION]` as for `--fault`
    /// (fidelity mode); a time already past acts before the next tick.
    fn inject(&mut self, fault: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut a = Argv::default();
        a.text("--fault", Some(fault))?;
        self.inner.inject(&a.0[1]).map_err(py_err)
    }

    /// The summary of the run so far, as `loopy run` for this long writes it.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.inner.summary_json().map_err(py_err)?;
        parse_json(py, &text)
    }

    fn __repr__(&self) -> String {
        let r = self.inner.ring();
        format!(
            "<loopy.Ring: {} cells, {} mode, t = {} s>",
            r.len(),
            r.mode().name(),
            r.time_s()
        )
    }
}

/// The metrics of a recorded motion, as `loopy analyze` measures them.
#[pyfunction]
#[pyo3(signature = (
    path, *, markers=None, from_=None, to=None, model=None, params=None,
    max_gap=None, vertical=None, format=None, out=None, json=None,
))]
#[allow(clippy::too_many_arguments)]
fn analyze<'py>(
    py: Python<'py>,
    path: &Bound<'py, PyAny>,
    markers: Option<&Bound<'py, PyAny>>,
    from_: Option<&Bound<'py, PyAny>>,
    to: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    params: Option<&Bound<'py, PyAny>>,
    max_gap: Option<&Bound<'py, PyAny>>,
    vertical: Option<&Bound<'py, PyAny>>,
    format: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    json: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut a = Argv::default();
    a.path("FILE", Some(path))?;
    // The file is positional: no flag before it.
    a.0.remove(0);
    a.names("--markers", markers)?;
    a.real("--from", from_)?;
    a.real("--to", to)?;
    a.text("--model", model)?;
    a.params(params)?;
    a.real("--max-gap", max_gap)?;
    a.text("--vertical", vertical)?;
    a.text("--format", format)?;
    a.path("--out", out)?;
    a.path("--json", json)?;
    let text = py.detach(|| api::analyze(&a.0)).map_err(py_err)?;
    parse_json(py, &text)
}

/// The linear growth rate of every ring mode, as `loopy dispersion` prints it.
#[pyfunction]
#[pyo3(signature = (cells=None, preset=None, *, params=None))]
fn dispersion<'py>(
    py: Python<'py>,
    cells: Option<&Bound<'py, PyAny>>,
    preset: Option<&Bound<'py, PyAny>>,
    params: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut a = Argv::default();
    a.int("--cells", cells)?;
    a.text("--preset", preset)?;
    a.params(params)?;
    let r = api::dispersion(&a.0).map_err(py_err)?;
    let d = PyDict::new(py);
    let k: Vec<f64> = (0..r.growth.len()).map(|k| k as f64).collect();
    d.set_item("k", PyArray1::from_vec(py, k))?;
    d.set_item("growth", PyArray1::from_vec(py, r.growth))?;
    d.set_item("band", r.band)?;
    d.set_item("lobes", r.lobes)?;
    d.set_item("fastest", r.fastest)?;
    Ok(d)
}

/// The parameter presets: name to description, as `loopy presets` lists them.
#[pyfunction]
fn presets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for p in cell_firmware::Preset::ALL {
        d.set_item(p.name(), p.description())?;
    }
    Ok(d)
}

/// Loopy, the ring of servo cells that grows lobes, from Python.
#[pymodule]
fn loopy(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(dispersion, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_class::<Ring>()?;
    m.add_class::<RunResult>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
