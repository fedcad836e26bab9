//! `hsg._hsg`, the extension module under the Python package `hsg` (python/hsg/): the thin
//! layer between Python and the hsg library, as `src/main.rs` is for the CLI.
//!
//! - [`segment`]: `hsg segment` on CSV paths or arrays, through the CLI's own flag parser and
//!   [`hsg::commands::pipeline::segment_demonstrations`], so both give the same numbers.
//! - [`Simulator`]: one built-in simulator (the room, the ant maze) stepped from Python; the
//!   Gymnasium environments of python/hsg/envs.py wrap it.
//! - [`VectorSimulator`]: N of them stepped in one call, without a Python loop per copy.
//!
//! Observations and rewards are written into numpy arrays the caller hands in (the buffer
//! protocol), so a step allocates nothing here. hsg's bad-input errors become `ValueError`s
//! with the CLI's message; its other failures `RuntimeError`s.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use clap::Parser;
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use hsg::cli::SegmentArgs;
use hsg::env::{Action, ActionSpace, Env, Simulator as Kind, SimulatorSettings};

/// hsg's error as Python's: bad input is a `ValueError`, a failure at run time a `RuntimeError`.
fn to_py(e: hsg::Error) -> PyErr {
    if e.is_bad_input() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// `hsg segment`'s flags, parsed as the CLI parses them (the same defaults, checks and messages).
#[derive(Parser)]
#[command(name = "hsg.segment", no_binary_name = true)]
struct SegmentCall {
    #[command(flatten)]
    args: SegmentArgs,
}

/// One demonstration source: a CSV path, or a table (name, column names, row-major float64
/// values as bytes).
#[derive(FromPyObject)]
enum DemoInput<'py> {
    Path(PathBuf),
    Table(String, Vec<String>, Bound<'py, PyBytes>),
}

/// TSC on `demos` with `hsg segment`'s `flags` (`["--rho", "0.9", "--features", "x,y"]`):
/// subgoals.json's text, and the feature choice's lines when no features were named.
#[pyfunction]
fn segment(py: Python<'_>, demos: Vec<DemoInput<'_>>, flags: Vec<String>) -> PyResult<(String, Vec<String>)> {
    // The positional demos argument is required by the CLI; the demos themselves come from `demos`.
    let call = SegmentCall::try_parse_from(std::iter::once("-".to_owned()).chain(flags)).map_err(|e| {
        let text = e.render().to_string();
        PyValueError::new_err(text.lines().next().unwrap_or_default().trim_start_matches("error: ").to_owned())
    })?;
    let mut all = Vec::new();
    for demo in demos {
        match demo {
            DemoInput::Path(path) => all.extend(hsg::demo::read_demonstrations(&path).map_err(to_py)?),
            DemoInput::Table(name, columns, bytes) => {
                let values: Vec<f64> = bytes
                    .as_bytes()
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                    .collect();
                all.extend(hsg::demo::from_table(Path::new(&name), columns, values).map_err(to_py)?);
            }
        }
    }
    let (subgoals, chosen) = py
        .allow_threads(|| hsg::commands::pipeline::segment_demonstrations(all, &call.args, &hsg::progress::Silent))
        .map_err(to_py)?;
    Ok((subgoals.to_json(), chosen))
}

/// Makes simulators of kind `name` (`room`, `antmaze`) with its config section `settings` (JSON
/// of the keys a train config's `[room]` or `[antmaze]` takes).
fn open(name: &str, settings: &str, n: usize) -> PyResult<Vec<Box<dyn Env + Send>>> {
    let kind = match Kind::named(name) {
        Some(kind @ (Kind::Room | Kind::AntMaze)) => kind,
        _ => return Err(PyValueError::new_err(format!("unknown simulator \"{name}\"; expected room or antmaze"))),
    };
    let mut all = SimulatorSettings::default();
    match kind {
        Kind::Room => {
            all.room = settings_of(name, settings)?;
            all.room.check().map_err(|(key, why)| PyValueError::new_err(format!("{key}: {why}")))?;
        }
        _ => {
            all.antmaze = settings_of(name, settings)?;
            all.antmaze.check().map_err(|(key, why)| PyValueError::new_err(format!("{key}: {why}")))?;
        }
    }
    kind.open(&all, None, n).map_err(to_py)
}

/// A settings section from its JSON; the error names the key (`max_steps: invalid type ...`),
/// without serde's position in the JSON the Python side wrote.
fn settings_of<T: serde::de::DeserializeOwned>(name: &str, json: &str) -> PyResult<T> {
    serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(json)).map_err(|e| {
        let (path, inner) = (e.path().to_string(), e.into_inner().to_string());
        let inner = inner.split(" at line ").next().unwrap_or_default().to_owned();
        let key = if path == "." { String::new() } else { format!("{path}: ") };
        PyValueError::new_err(format!("{name} settings: {key}{inner}"))
    })
}

/// The action Python passed: an integer (discrete) or a sequence of floats (continuous).
#[derive(FromPyObject)]
enum PyAction {
    Discrete(usize),
    Continuous(Vec<f64>),
}

impl From<PyAction> for Action {
    fn from(a: PyAction) -> Self {
        match a {
            PyAction::Discrete(i) => Action::Discrete(i),
            PyAction::Continuous(v) => Action::Continuous(v),
        }
    }
}

/// The action space as Python reads it: `("discrete", names)` or `("box", dim, low, high)`.
fn action_space_tuple(py: Python<'_>, space: ActionSpace) -> PyResult<PyObject> {
    Ok(match space {
        ActionSpace::Discrete(names) => ("discrete", names).into_pyobject(py)?.into_any().unbind(),
        ActionSpace::Continuous { dim, low, high } => ("box", dim, low, high).into_pyobject(py)?.into_any().unbind(),
    })
}

/// Copies `values` into the caller's float64 array `out`, which must hold exactly as many.
fn fill(py: Python<'_>, out: &PyBuffer<f64>, values: &[f64]) -> PyResult<()> {
    out.copy_from_slice(py, values)
}

fn frame_bytes(py: Python<'_>, env: &dyn Env) -> (Py<PyBytes>, usize, usize) {
    let frame = env.render();
    (PyBytes::new(py, &frame.rgb).unbind(), frame.height, frame.width)
}

/// One simulator, stepped from Python.
#[pyclass(module = "hsg._hsg")]
struct Simulator {
    env: Mutex<Box<dyn Env + Send>>,
}

impl Simulator {
    fn env(&self) -> std::sync::MutexGuard<'_, Box<dyn Env + Send>> {
        self.env.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[pymethods]
impl Simulator {
    /// A simulator `name` (`room`, `antmaze`) with its settings as JSON.
    #[new]
    fn new(name: &str, settings: &str) -> PyResult<Self> {
        let env = open(name, settings, 1)?.remove(0);
        Ok(Simulator { env: Mutex::new(env) })
    }

    /// The observation's feature names, in order.
    fn feature_names(&self) -> Vec<&'static str> {
        self.env().feature_names().to_vec()
    }

    /// Each feature's (low, high).
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let space = self.env().observation_space();
        (space.low, space.high)
    }

    /// `("discrete", names)` or `("box", dim, low, high)`.
    fn action_space(&self, py: Python<'_>) -> PyResult<PyObject> {
        action_space_tuple(py, self.env().action_space())
    }

    /// Starts an episode whose every random choice `seed` fixes; its first observation into `out`.
    fn reset(&self, py: Python<'_>, seed: u64, out: PyBuffer<f64>) -> PyResult<()> {
        let mut env = self.env();
        env.reset(seed);
        fill(py, &out, env.observation())
    }

    /// One step: the observation into `out`; returns (reward, terminated, truncated, success).
    fn step(&self, py: Python<'_>, action: PyAction, out: PyBuffer<f64>) -> PyResult<(f64, bool, bool, bool)> {
        let mut env = self.env();
        let step = env.step(&action.into()).map_err(|e| PyValueError::new_err(e.to_string()))?;
        fill(py, &out, env.observation())?;
        Ok((step.reward, step.terminated, step.truncated, env.is_success(&step)))
    }

    /// The current picture: (RGB bytes, height, width).
    fn render(&self, py: Python<'_>) -> (Py<PyBytes>, usize, usize) {
        frame_bytes(py, self.env().as_ref())
    }
}

/// `n` simulators of one kind stepped together, resetting each on the step after its episode
/// ends (Gymnasium's next-step autoreset): that step ignores its action, returns the new
/// episode's first observation, reward 0 and neither end flag. Episode seeds: `seed + k * n + i`
/// for copy i's episode k, after a reset with `seed`.
#[pyclass(module = "hsg._hsg")]
struct VectorSimulator {
    envs: Mutex<Vec<Box<dyn Env + Send>>>,
    state: Mutex<VectorState>,
    dim: usize,
}

struct VectorState {
    seed: u64,
    /// Episodes each copy has begun since the last reset.
    episodes: Vec<u64>,
    /// The copies whose episode ended on the last step.
    ended: Vec<bool>,
}

#[pymethods]
impl VectorSimulator {
    /// `n` simulators `name` with settings as JSON.
    #[new]
    fn new(name: &str, settings: &str, n: usize) -> PyResult<Self> {
        if n == 0 {
            return Err(PyValueError::new_err("num_envs: must be at least 1"));
        }
        let envs = open(name, settings, n)?;
        let dim = envs[0].feature_names().len();
        let state = VectorState { seed: 0, episodes: vec![0; n], ended: vec![false; n] };
        Ok(VectorSimulator { envs: Mutex::new(envs), state: Mutex::new(state), dim })
    }

    /// Resets every copy (copy i with episode seed `seed + i`); observations into `out`, n x dim.
    fn reset(&self, py: Python<'_>, seed: u64, out: PyBuffer<f64>) -> PyResult<()> {
        let mut envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut state = self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        state.seed = seed;
        let mut all = Vec::with_capacity(envs.len() * self.dim);
        for (i, env) in envs.iter_mut().enumerate() {
            env.reset(seed.wrapping_add(i as u64));
            all.extend_from_slice(env.observation());
            state.episodes[i] = 1;
            state.ended[i] = false;
        }
        fill(py, &out, &all)
    }

    /// One step of every copy with `actions` (n integers, or n x dim floats row-major):
    /// observations into `obs` (n x dim), rewards into `rewards`, end flags into `terminated`,
    /// `truncated` and `success` (float64 0/1 each).
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        py: Python<'_>,
        actions: PyBuffer<f64>,
        obs: PyBuffer<f64>,
        rewards: PyBuffer<f64>,
        terminated: PyBuffer<f64>,
        truncated: PyBuffer<f64>,
        success: PyBuffer<f64>,
    ) -> PyResult<()> {
        let mut envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut state = self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let actions = actions.to_vec(py)?;
        let n = envs.len();
        let discrete = matches!(envs[0].action_space(), ActionSpace::Discrete(_));
        let per = if discrete { 1 } else { actions.len() / n.max(1) };
        if actions.len() != n * per || per == 0 {
            return Err(PyValueError::new_err(format!("actions: expected {n} rows, got {} values", actions.len())));
        }
        let dim = self.dim;
        let (mut o, mut r) = (vec![0.0; n * dim], vec![0.0; n]);
        let (mut te, mut tr, mut su) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        // Plain borrows (a guard cannot cross to the thread that steps without the GIL).
        let (envs, state) = (&mut *envs, &mut *state);
        let result: Result<(), String> = py.allow_threads(|| {
            for (i, env) in envs.iter_mut().enumerate() {
                if state.ended[i] {
                    let k = state.episodes[i];
                    env.reset(state.seed.wrapping_add(k * n as u64 + i as u64));
                    state.episodes[i] += 1;
                    state.ended[i] = false;
                } else {
                    let row = &actions[i * per..(i + 1) * per];
                    let action = if discrete {
                        let a = row[0];
                        if a < 0.0 || a.fract() != 0.0 {
                            return Err(format!("actions[{i}]: expected an action index, got {a}"));
                        }
                        Action::Discrete(a as usize)
                    } else {
                        Action::Continuous(row.to_vec())
                    };
                    let s = env.step(&action).map_err(|e| format!("actions[{i}]: {e}"))?;
                    r[i] = s.reward;
                    te[i] = f64::from(u8::from(s.terminated));
                    tr[i] = f64::from(u8::from(s.truncated));
                    su[i] = f64::from(u8::from(env.is_success(&s)));
                    state.ended[i] = s.done();
                }
                o[i * dim..(i + 1) * dim].copy_from_slice(env.observation());
            }
            Ok(())
        });
        result.map_err(PyValueError::new_err)?;
        fill(py, &obs, &o)?;
        fill(py, &rewards, &r)?;
        fill(py, &terminated, &te)?;
        fill(py, &truncated, &tr)?;
        fill(py, &success, &su)
    }

    /// Copy `index`'s current picture: (RGB bytes, height, width).
    fn render(&self, py: Python<'_>, index: usize) -> PyResult<(Py<PyBytes>, usize, usize)> {
        let envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let env = envs
            .get(index)
            .ok_or_else(|| PyValueError::new_err(format!("index: {index} is not below {}", envs.len())))?;
        Ok(frame_bytes(py, env.as_ref()))
    }
}

/// The module.
#[pymodule]
fn _hsg(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(segment, m)?)?;
    m.add_class::<Simulator>()?;
    m.add_class::<VectorSimulator>()?;
    Ok(())
}
