//! The NoMaD graphs on tract: loading with name, type and shape checks, the context
//! (either layout), the distance head, and the noise network as a [`NoisePredictor`].
//!
//! Graphs come in as bytes (the caller reads the model directory), so this module does no
//! file I/O. Batch sizes are fixed at load time: 1 for the encoders, N (the candidate count)
//! for the noise network, so tract can optimize every graph for its concrete shapes.
//!
//! With the `split` layout each camera frame is encoded once by `obs_encoder.onnx`; the last
//! P + 1 encodings are kept and only the goal encoder and the fusion run per cycle.
//!
//! Scoring a route's window ([`NomadModel::window_contexts`]): with the `split` layout and
//! [`NomadModel::set_goal_batch`], the goal encoder, the fusion and the distance head run
//! once for the whole window at batch B (the window's largest size; a shorter window is
//! padded with its last node), on the one observation encoding of the cycle. The graphs
//! need symbolic batch axes for that (`export.py` writes them); the `nomad3` layout, whose
//! one encoder graph encodes the observation with the goal, runs once per node.

use std::collections::VecDeque;
use std::sync::Arc;

use tract_linalg::multithread::{Executor, multithread_tract_scope};
use tract_onnx::prelude::*;

use super::SemanticError;
use super::model_config::{Layout, ModelConfig};
use super::sampler::{NoisePredictor, NoiseSource, decode_actions, sample};
use super::schedule::DdpmSchedule;
use crate::planner::Trajectory;

fn model_err(graph: &str, e: impl std::fmt::Display) -> SemanticError {
    SemanticError::Model(format!("{graph}: {e}"))
}

/// One optimized graph with its expected input names.
#[derive(Debug, Clone)]
pub struct Graph {
    name: String,
    plan: Arc<TypedRunnableModel>,
    inputs: Vec<InputSpec>,
}

/// The time one kind of operation took in a profiled graph ([`Graph::profile_on`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OpTime {
    /// The operation's name in tract's optimized graph (`Conv`, `EinSum`, `Add`, ...).
    pub op: String,
    /// Time over all runs.
    pub total: std::time::Duration,
    /// Nodes of this kind in the graph.
    pub nodes: usize,
}

/// The element type and shape of one graph input.
#[derive(Debug, Clone)]
pub struct InputSpec {
    /// ONNX input name.
    pub name: &'static str,
    /// f32 or i64.
    pub datum: DatumType,
    /// Concrete shape.
    pub shape: Vec<usize>,
}

impl Graph {
    /// Loads ONNX `bytes`, checks that the inputs are exactly `inputs` (names in order),
    /// fixes their types and shapes, and optimizes.
    pub fn load(name: &str, bytes: &[u8], inputs: &[InputSpec]) -> Result<Self, SemanticError> {
        let mut model = tract_onnx::onnx()
            .model_for_read(&mut &bytes[..])
            .map_err(|e| model_err(name, format!("not a readable ONNX graph: {e}")))?;
        let outlets = model
            .input_outlets()
            .map_err(|e| model_err(name, e))?
            .to_vec();
        let names: Vec<String> = outlets
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        let want: Vec<&str> = inputs.iter().map(|i| i.name).collect();
        if names != want {
            return Err(model_err(
                name,
                format!("inputs are {names:?}, the model contract expects {want:?}"),
            ));
        }
        for (i, spec) in inputs.iter().enumerate() {
            model
                .set_input_fact(i, InferenceFact::dt_shape(spec.datum, spec.shape.clone()))
                .map_err(|e| model_err(name, e))?;
        }
        let plan = model
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| {
                model_err(
                    name,
                    format!(
                        "does not fit the inputs {:?}: {e}",
                        inputs
                            .iter()
                            .map(|i| (i.name, &i.shape))
                            .collect::<Vec<_>>()
                    ),
                )
            })?;
        Ok(Self {
            name: name.to_string(),
            plan,
            inputs: inputs.to_vec(),
        })
    }

    /// The graph's name (its file).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Runs the graph `runs` times on `executor` with fixed inputs of its contract's shapes and
    /// adds up the time each kind of operation takes, read from `clock` (a monotonic time,
    /// injected) around every node; the slowest first.
    pub fn profile_on(
        &self,
        executor: &Executor,
        runs: usize,
        clock: &dyn Fn() -> std::time::Duration,
    ) -> Result<Vec<OpTime>, SemanticError> {
        let inputs: TVec<TValue> = self
            .inputs
            .iter()
            .map(|spec| {
                let n: usize = spec.shape.iter().product();
                if spec.datum == DatumType::I64 {
                    i64_tensor(&spec.shape, &vec![0; n])
                } else {
                    let v: Vec<f32> = (0..n).map(|i| (i % 251) as f32 / 125.0 - 1.0).collect();
                    f32_tensor(&spec.shape, &v)
                }
            })
            .collect::<Result<_, _>>()?;
        let mut by_op: std::collections::BTreeMap<String, (std::time::Duration, Vec<usize>)> =
            Default::default();
        for _ in 0..runs {
            let mut state =
                TypedSimpleState::new(&self.plan).map_err(|e| model_err(&self.name, e))?;
            multithread_tract_scope(executor.clone(), || {
                state.run_plan_with_eval(inputs.clone(), |ctx, op_state, node, input| {
                    let t0 = clock();
                    let out = tract_onnx::tract_core::plan::eval(ctx, op_state, node, input);
                    let entry = by_op.entry(node.op().name().to_string()).or_default();
                    entry.0 += clock().saturating_sub(t0);
                    if !entry.1.contains(&node.id) {
                        entry.1.push(node.id);
                    }
                    out
                })
            })
            .map_err(|e| model_err(&self.name, e))?;
        }
        let mut times: Vec<OpTime> = by_op
            .into_iter()
            .map(|(op, (total, nodes))| OpTime {
                op,
                total,
                nodes: nodes.len(),
            })
            .collect();
        times.sort_by_key(|t| std::cmp::Reverse(t.total));
        Ok(times)
    }

    /// Runs the graph on `executor` and returns its first output as f32 values.
    pub fn run_on(
        &self,
        executor: &Executor,
        inputs: TVec<TValue>,
    ) -> Result<Vec<f32>, SemanticError> {
        let out = multithread_tract_scope(executor.clone(), || self.plan.run(inputs))
            .map_err(|e| model_err(&self.name, e))?;
        let first = out
            .first()
            .ok_or_else(|| model_err(&self.name, "no output"))?;
        let view = first
            .to_plain_array_view::<f32>()
            .map_err(|e| model_err(&self.name, format!("output is not f32: {e}")))?;
        let v: Vec<f32> = view.iter().copied().collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SemanticError::NonFinite("model output"));
        }
        Ok(v)
    }
}

fn f32_tensor(shape: &[usize], data: &[f32]) -> Result<TValue, SemanticError> {
    Tensor::from_shape(shape, data)
        .map(|t| t.into())
        .map_err(|e| SemanticError::Shape(e.to_string()))
}

fn i64_tensor(shape: &[usize], data: &[i64]) -> Result<TValue, SemanticError> {
    Tensor::from_shape(shape, data)
        .map(|t| t.into())
        .map_err(|e| SemanticError::Shape(e.to_string()))
}

enum Encoders {
    Nomad3 {
        encoder: Graph,
    },
    Split {
        obs: Graph,
        goal: Graph,
        fusion: Graph,
        cache: VecDeque<Vec<f32>>,
        /// The goal encoder, fusion and distance graphs as loaded, for batched copies.
        bytes: Arc<[Vec<u8>; 3]>,
        batched: Option<Box<Batched>>,
    },
}

/// The goal encoder, fusion and distance head at a batch of `size` goals.
struct Batched {
    size: usize,
    goal: Graph,
    fusion: Graph,
    distance: Graph,
}

fn goal_specs(config: &ModelConfig, batch: usize) -> [InputSpec; 2] {
    let [w, h] = config.image_size;
    let shape = vec![batch, 3, h, w];
    [
        InputSpec {
            name: "current_img",
            datum: DatumType::F32,
            shape: shape.clone(),
        },
        InputSpec {
            name: "goal_img",
            datum: DatumType::F32,
            shape,
        },
    ]
}

fn fusion_specs(config: &ModelConfig, batch: usize) -> [InputSpec; 3] {
    let d = config.encoding_size;
    [
        InputSpec {
            name: "obs_tokens",
            datum: DatumType::F32,
            shape: vec![batch, config.context_size + 1, d],
        },
        InputSpec {
            name: "goal_token",
            datum: DatumType::F32,
            shape: vec![batch, d],
        },
        InputSpec {
            name: "input_goal_mask",
            datum: DatumType::I64,
            shape: vec![batch],
        },
    ]
}

fn distance_specs(config: &ModelConfig, batch: usize) -> [InputSpec; 1] {
    [InputSpec {
        name: "obsgoal_cond",
        datum: DatumType::F32,
        shape: vec![batch, config.encoding_size],
    }]
}

/// A loaded model directory: config, encoders, noise net and distance head.
pub struct NomadModel {
    config: ModelConfig,
    schedule: DdpmSchedule,
    encoders: Encoders,
    noise: Graph,
    distance: Graph,
    samples: usize,
    executor: Executor,
    threads: usize,
}

impl std::fmt::Debug for NomadModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NomadModel")
            .field("config", &self.config)
            .field("samples", &self.samples)
            .finish()
    }
}

impl NomadModel {
    /// Loads a model from its `model.toml` text and a reader of its graph files by name,
    /// for `samples` candidates per cycle.
    pub fn load(
        model_toml: &str,
        mut read: impl FnMut(&str) -> Result<Vec<u8>, SemanticError>,
        samples: usize,
    ) -> Result<Self, SemanticError> {
        let config = ModelConfig::from_toml_str(model_toml).map_err(|e| {
            SemanticError::Model(format!("model.toml: {}", crate::error::chain(&e)))
        })?;
        if samples == 0 || samples > 256 {
            return Err(SemanticError::Shape("samples must be 1-256".into()));
        }
        let schedule = config.schedule().map_err(|e| {
            SemanticError::Model(format!("model.toml: {}", crate::error::chain(&e)))
        })?;
        let [w, h] = config.image_size;
        let d = config.encoding_size;
        let p1 = config.context_size + 1;
        let t = config.trajectory_length;
        let f = DatumType::F32;
        let spec = |name, datum, shape: &[usize]| InputSpec {
            name,
            datum,
            shape: shape.to_vec(),
        };
        let encoders = match config.layout {
            Layout::Nomad3 => Encoders::Nomad3 {
                encoder: Graph::load(
                    "encoder.onnx",
                    &read("encoder.onnx")?,
                    &[
                        spec("obs_img", f, &[1, 3 * p1, h, w]),
                        spec("goal_img", f, &[1, 3, h, w]),
                        spec("input_goal_mask", DatumType::I64, &[1]),
                    ],
                )?,
            },
            Layout::Split => {
                let goal_bytes = read("goal_encoder.onnx")?;
                let fusion_bytes = read("fusion.onnx")?;
                let distance_bytes = read("distance.onnx")?;
                Encoders::Split {
                    obs: Graph::load(
                        "obs_encoder.onnx",
                        &read("obs_encoder.onnx")?,
                        &[spec("frame", f, &[1, 3, h, w])],
                    )?,
                    goal: Graph::load("goal_encoder.onnx", &goal_bytes, &goal_specs(&config, 1))?,
                    fusion: Graph::load("fusion.onnx", &fusion_bytes, &fusion_specs(&config, 1))?,
                    cache: VecDeque::new(),
                    bytes: Arc::new([goal_bytes, fusion_bytes, distance_bytes]),
                    batched: None,
                }
            }
        };
        let noise = Graph::load(
            "noise_pred.onnx",
            &read("noise_pred.onnx")?,
            &[
                spec("sample", f, &[samples, t, 2]),
                spec("timestep", DatumType::I64, &[samples]),
                spec("global_cond", f, &[samples, d]),
            ],
        )?;
        let distance_bytes = match &encoders {
            Encoders::Split { bytes, .. } => bytes[2].clone(),
            Encoders::Nomad3 { .. } => read("distance.onnx")?,
        };
        let distance = Graph::load(
            "distance.onnx",
            &distance_bytes,
            &distance_specs(&config, 1),
        )?;
        Ok(Self {
            config,
            schedule,
            encoders,
            noise,
            distance,
            samples,
            executor: Executor::SingleThread,
            threads: 1,
        })
    }

    /// Profiles the graphs that compute the context and the noise net
    /// ([`Graph::profile_on`], `runs` runs each, on this model's threads): `split`, the
    /// observation encoder, goal encoder and fusion; `nomad3`, the encoder; then the noise
    /// net at N samples.
    pub fn profile(
        &self,
        runs: usize,
        clock: &dyn Fn() -> std::time::Duration,
    ) -> Result<Vec<(String, Vec<OpTime>)>, SemanticError> {
        let graphs: Vec<&Graph> = match &self.encoders {
            Encoders::Nomad3 { encoder } => vec![encoder, &self.noise],
            Encoders::Split {
                obs, goal, fusion, ..
            } => vec![obs, goal, fusion, &self.noise],
        };
        graphs
            .into_iter()
            .map(|g| {
                Ok((
                    g.name().to_owned(),
                    g.profile_on(&self.executor, runs, clock)?,
                ))
            })
            .collect()
    }

    /// Runs the graphs' matrix products on `threads` threads (1 = single-threaded).
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SemanticError> {
        if threads == 0 || threads > 256 {
            return Err(SemanticError::Model("threads must be 1-256".into()));
        }
        self.executor = if threads == 1 {
            Executor::SingleThread
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .thread_name(|i| format!("semgeonav-tract-{i}"))
                .num_threads(threads)
                .build()
                .map_err(|e| {
                    SemanticError::Model(format!("cannot start {threads} threads: {e}"))
                })?;
            Executor::MultiThread(Arc::new(pool))
        };
        self.threads = threads;
        Ok(())
    }

    /// Threads used by the graphs.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The model's `model.toml`.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// Context c_t from the stacked observation frames [3 (P + 1), H, W] (oldest first) and
    /// the goal image [3, H, W], both preprocessed: the encoders of eq. 1 and the transformer
    /// of eq. 2, in the ONNX graphs, with the goal used (goal mask 0).
    pub fn context(&mut self, obs: &[f32], goal: &[f32]) -> Result<Vec<f32>, SemanticError> {
        self.context_with_mask(obs, goal, 0)
    }

    /// Context c_t without a goal (NoMaD's goal mask 1, exploration): the transformer does
    /// not attend to the goal token. Only models trained with goal masking propose anything
    /// sensible from it.
    pub fn explore_context(&mut self, obs: &[f32]) -> Result<Vec<f32>, SemanticError> {
        let [w, h] = self.config.image_size;
        let blank = vec![0.0f32; 3 * h * w];
        self.context_with_mask(obs, &blank, 1)
    }

    /// Prepares the `split` layout's goal encoder, fusion and distance head for windows of
    /// up to `batch` goals ([`Self::window_contexts`] then runs them once per cycle); a
    /// batch of 1 or the `nomad3` layout keeps one run per goal.
    pub fn set_goal_batch(&mut self, batch: usize) -> Result<(), SemanticError> {
        if batch == 0 || batch > 256 {
            return Err(SemanticError::Shape("goal batch must be 1-256".into()));
        }
        let config = self.config.clone();
        if let Encoders::Split { bytes, batched, .. } = &mut self.encoders {
            *batched = if batch == 1 {
                None
            } else {
                Some(Box::new(Batched {
                    size: batch,
                    goal: Graph::load("goal_encoder.onnx", &bytes[0], &goal_specs(&config, batch))?,
                    fusion: Graph::load("fusion.onnx", &bytes[1], &fusion_specs(&config, batch))?,
                    distance: Graph::load(
                        "distance.onnx",
                        &bytes[2],
                        &distance_specs(&config, batch),
                    )?,
                }))
            };
        }
        Ok(())
    }

    /// The contexts and predicted distances of the stacked observation frames against each
    /// of `goals` (preprocessed node images): [`Self::context`] and [`Self::distance`] per
    /// goal, batched where [`Self::set_goal_batch`] prepared it.
    pub fn window_contexts(
        &mut self,
        obs: &[f32],
        goals: &[&[f32]],
    ) -> Result<(Vec<Vec<f32>>, Vec<f64>), SemanticError> {
        let [w, h] = self.config.image_size;
        let p1 = self.config.context_size + 1;
        let d = self.config.encoding_size;
        let frame = 3 * h * w;
        let batch = match &self.encoders {
            Encoders::Split {
                batched: Some(b), ..
            } if goals.len() > 1 && goals.len() <= b.size => b.size,
            _ => 0,
        };
        if batch == 0 {
            let mut contexts = Vec::with_capacity(goals.len());
            let mut distances = Vec::with_capacity(goals.len());
            for g in goals {
                let ctx = self.context(obs, g)?;
                distances.push(f64::from(self.distance(&ctx)?));
                contexts.push(ctx);
            }
            return Ok((contexts, distances));
        }
        if obs.len() != p1 * frame || goals.iter().any(|g| g.len() != frame) {
            return Err(SemanticError::Shape(format!(
                "observation {} values and goals of {:?}, expected {} and {frame}",
                obs.len(),
                goals.iter().map(|g| g.len()).collect::<Vec<_>>(),
                p1 * frame
            )));
        }
        let Encoders::Split {
            obs: obs_graph,
            cache,
            batched: Some(b),
            ..
        } = &mut self.encoders
        else {
            return Err(SemanticError::Shape("no batched goal graphs".into()));
        };
        let current = &obs[(p1 - 1) * frame..];
        let last = goals[goals.len() - 1];
        let mut currents = Vec::with_capacity(batch * frame);
        let mut goal_imgs = Vec::with_capacity(batch * frame);
        for i in 0..batch {
            currents.extend_from_slice(current);
            goal_imgs.extend_from_slice(goals.get(i).copied().unwrap_or(last));
        }
        let goal_tokens = b.goal.run_on(
            &self.executor,
            tvec!(
                f32_tensor(&[batch, 3, h, w], &currents)?,
                f32_tensor(&[batch, 3, h, w], &goal_imgs)?
            ),
        )?;
        let tokens = split_tokens(obs_graph, &self.executor, cache, obs, p1, [h, w])?;
        let repeated: Vec<f32> = (0..batch).flat_map(|_| tokens.iter().copied()).collect();
        let ctx = b.fusion.run_on(
            &self.executor,
            tvec!(
                f32_tensor(&[batch, p1, d], &repeated)?,
                f32_tensor(&[batch, d], &goal_tokens)?,
                i64_tensor(&[batch], &vec![0; batch])?
            ),
        )?;
        if ctx.len() != batch * d {
            return Err(SemanticError::Shape(format!(
                "batched context has {} values, expected {batch} x {d}",
                ctx.len()
            )));
        }
        let dist = b
            .distance
            .run_on(&self.executor, tvec!(f32_tensor(&[batch, d], &ctx)?))?;
        if dist.len() != batch {
            return Err(SemanticError::Shape(format!(
                "batched distance has {} values for {batch} goals",
                dist.len()
            )));
        }
        let n = goals.len();
        Ok((
            ctx.chunks_exact(d).take(n).map(<[f32]>::to_vec).collect(),
            dist.iter().take(n).map(|x| f64::from(*x)).collect(),
        ))
    }

    fn context_with_mask(
        &mut self,
        obs: &[f32],
        goal: &[f32],
        mask: i64,
    ) -> Result<Vec<f32>, SemanticError> {
        let [w, h] = self.config.image_size;
        let p1 = self.config.context_size + 1;
        let frame = 3 * h * w;
        if obs.len() != p1 * frame || goal.len() != frame {
            return Err(SemanticError::Shape(format!(
                "observation {} and goal {} values, expected {} and {frame}",
                obs.len(),
                goal.len(),
                p1 * frame
            )));
        }
        let ctx = match &mut self.encoders {
            Encoders::Nomad3 { encoder } => encoder.run_on(
                &self.executor,
                tvec!(
                    f32_tensor(&[1, 3 * p1, h, w], obs)?,
                    f32_tensor(&[1, 3, h, w], goal)?,
                    i64_tensor(&[1], &[mask])?
                ),
            )?,
            Encoders::Split {
                obs: obs_graph,
                goal: goal_graph,
                fusion,
                cache,
                ..
            } => {
                let current = &obs[(p1 - 1) * frame..];
                let goal_token = goal_graph.run_on(
                    &self.executor,
                    tvec!(
                        f32_tensor(&[1, 3, h, w], current)?,
                        f32_tensor(&[1, 3, h, w], goal)?
                    ),
                )?;
                let tokens = split_tokens(obs_graph, &self.executor, cache, obs, p1, [h, w])?;
                fusion.run_on(
                    &self.executor,
                    tvec!(
                        f32_tensor(&[1, p1, self.config.encoding_size], &tokens)?,
                        f32_tensor(&[1, self.config.encoding_size], &goal_token)?,
                        i64_tensor(&[1], &[mask])?
                    ),
                )?
            }
        };
        if ctx.len() != self.config.encoding_size {
            return Err(SemanticError::Shape(format!(
                "context has {} values, model.toml says encoding_size = {}",
                ctx.len(),
                self.config.encoding_size
            )));
        }
        Ok(ctx)
    }

    /// The temporal distance to the goal predicted from the context (d^_t of eq. 5).
    pub fn distance(&self, context: &[f32]) -> Result<f32, SemanticError> {
        let d = self.config.encoding_size;
        let out = self
            .distance
            .run_on(&self.executor, tvec!(f32_tensor(&[1, d], context)?))?;
        out.first()
            .copied()
            .ok_or_else(|| model_err("distance.onnx", "empty output"))
    }

    /// N candidates in metres: samples of p(w_t | c_t) (eq. 3) after the K-step reverse
    /// process (eq. 4).
    pub fn candidates(
        &mut self,
        context: &[f32],
        noise: &mut dyn NoiseSource,
    ) -> Result<Vec<Trajectory>, SemanticError> {
        let normalized = self.normalized_actions(context, noise)?;
        decode_actions(
            &normalized,
            self.samples,
            self.config.trajectory_length,
            &self.config.action_stats,
            self.config.waypoint_spacing_m,
        )
    }

    /// The reverse process alone: normalized deltas [N, T, 2].
    pub fn normalized_actions(
        &mut self,
        context: &[f32],
        noise: &mut dyn NoiseSource,
    ) -> Result<Vec<f32>, SemanticError> {
        let schedule = self.schedule.clone();
        let (n, t) = (self.samples, self.config.trajectory_length);
        sample(self, &schedule, context, n, t, noise)
    }
}

/// Per-frame encodings of the observation stack, reusing the cached ones: when the newest
/// P frames of the previous call are the oldest P of this one, only the current frame is
/// encoded.
fn split_tokens(
    graph: &Graph,
    executor: &Executor,
    cache: &mut VecDeque<Vec<f32>>,
    obs: &[f32],
    p1: usize,
    [h, w]: [usize; 2],
) -> Result<Vec<f32>, SemanticError> {
    let frame = 3 * h * w;
    // The cache holds (frame pixels, encoding) pairs flattened: pixels first.
    let frames: Vec<&[f32]> = obs.chunks_exact(frame).collect();
    let mut out = Vec::new();
    let mut fresh = VecDeque::with_capacity(p1);
    for f in &frames {
        let hit = cache.iter().find(|c| &c[..frame] == *f);
        let enc = match hit {
            Some(c) => c[frame..].to_vec(),
            None => graph.run_on(executor, tvec!(f32_tensor(&[1, 3, h, w], f)?))?,
        };
        out.extend_from_slice(&enc);
        let mut entry = f.to_vec();
        entry.extend_from_slice(&enc);
        fresh.push_back(entry);
    }
    *cache = fresh;
    Ok(out)
}

impl NoisePredictor for NomadModel {
    fn predict(
        &mut self,
        sample: &[f32],
        n: usize,
        timestep: i64,
        context: &[f32],
    ) -> Result<Vec<f32>, SemanticError> {
        let t = self.config.trajectory_length;
        let d = self.config.encoding_size;
        if n != self.samples || context.len() != d {
            return Err(SemanticError::Shape(format!(
                "{n} samples with a {}-value context; the model was loaded for {} samples and D = {d}",
                context.len(),
                self.samples
            )));
        }
        let cond: Vec<f32> = context.iter().copied().cycle().take(n * d).collect();
        self.noise.run_on(
            &self.executor,
            tvec!(
                f32_tensor(&[n, t, 2], sample)?,
                i64_tensor(&[n], &vec![timestep; n])?,
                f32_tensor(&[n, d], &cond)?
            ),
        )
    }
}
