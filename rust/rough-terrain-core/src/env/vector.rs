//! The vector engine: N sub-environments stepped in one call over a rayon pool, writing into
//! caller-owned buffers (the Python binding passes NumPy arrays, so nothing is copied).
//!
//! # Autoreset (Gymnasium 1.x, `AutoresetMode.NEXT_STEP`)
//! When a sub-environment's step terminates or truncates, the observation, reward and flags of
//! that step are returned as they are; on the *next* call to [`VectorEnv::step`] that
//! sub-environment ignores its action and resets (continuing its own RNG stream), returning
//! the first observation of the new episode with reward 0 and both flags false, and
//! `reset[i] = true` with the episode's factor values in `factors`.
//!
//! # Divergence
//! A divergence anywhere truncates only the sub-environment it happened in; the others step
//! on, and the call does not fail:
//! - in a step: `truncated[i] = true`, end reason `Diverged`, the observation of the last valid
//!   state (as a single [`Env`]); the next call autoresets it;
//! - in the run-up of an autoreset: `truncated[i] = true`, `reset[i] = false`, reward and terms
//!   0, end reason `Diverged`, and the last valid observation (the ended episode's last); the
//!   next call tries a fresh reset, continuing the sub-environment's stream;
//! - in the run-up of an explicit [`VectorEnv::reset`]: the same, so that sub-environment
//!   resets at the next [`VectorEnv::step`] instead of the call raising.
//!
//! In each case [`Env::status`] of the sub-environment (`env(i).status()`) gives end reason
//! `Diverged` and the divergence text. Other errors (bad options, bad buffers) still fail the
//! call, with the first failing sub-environment named.
//!
//! # Determinism
//! Each sub-environment owns its configuration copy, RNG streams and simulator, and every step
//! is sequential arithmetic inside one sub-environment: sub-environment i seeded with s gives
//! the same bits as a single [`Env`] seeded with s and reset by hand after each episode end,
//! whatever the thread count.

use std::sync::Arc;

use rayon::prelude::*;

use super::config::{EnvConfig, ResetOptions};
use super::observation::ObservationLayout;
use super::outcome::{EndReason, NUM_TERMS};
use super::single::{check_action_values, Env};
use super::tasks::NominalCache;
use crate::error::{Result, SimError};
use crate::randomization::NUM_FACTORS;

/// Output buffers of one vector call, each with one row per sub-environment.
#[derive(Debug)]
pub struct VectorBuffers<'a> {
    /// Observations, N x obs_dim, row-major.
    pub obs: &'a mut [f32],
    /// Rewards, N.
    pub reward: &'a mut [f64],
    /// Terminated flags, N.
    pub terminated: &'a mut [bool],
    /// Truncated flags, N.
    pub truncated: &'a mut [bool],
    /// Reward terms, N x `task::NUM_TERMS` (zeros for a sub-environment that was reset).
    pub terms: &'a mut [f64],
    /// Whether the sub-environment was reset in this call, N.
    pub reset: &'a mut [bool],
    /// Factor values of the new episode, N x `NUM_FACTORS` (rows written only where `reset`).
    pub factors: &'a mut [f64],
    /// End reason codes (`EndReason as u8`), N.
    pub end: &'a mut [u8],
}

impl VectorBuffers<'_> {
    fn check(&self, n: usize, dim: usize) -> Result<()> {
        let sizes = [
            ("obs", self.obs.len(), n * dim),
            ("reward", self.reward.len(), n),
            ("terminated", self.terminated.len(), n),
            ("truncated", self.truncated.len(), n),
            ("terms", self.terms.len(), n * NUM_TERMS),
            ("reset", self.reset.len(), n),
            ("factors", self.factors.len(), n * NUM_FACTORS),
            ("end", self.end.len(), n),
        ];
        for (name, got, want) in sizes {
            if got != want {
                return Err(SimError::invalid(
                    name,
                    format!("{got} entries"),
                    format!("must have {want} entries for {n} sub-environments"),
                ));
            }
        }
        Ok(())
    }
}

/// N sub-environments of one configuration (see the module docs).
pub struct VectorEnv {
    envs: Vec<Env>,
    needs_reset: Vec<bool>,
    errors: Vec<Option<SimError>>,
    layout: Arc<ObservationLayout>,
    pool: rayon::ThreadPool,
}

impl std::fmt::Debug for VectorEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VectorEnv")
            .field("num_envs", &self.envs.len())
            .field("threads", &self.pool.current_num_threads())
            .finish()
    }
}

/// What one sub-environment did in one call.
struct Slot<'a> {
    env: &'a mut Env,
    needs_reset: &'a mut bool,
    error: &'a mut Option<SimError>,
    action: &'a [f32],
    obs: &'a mut [f32],
    reward: &'a mut f64,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    terms: &'a mut [f64],
    reset: &'a mut bool,
    factors: &'a mut [f64],
    end: &'a mut u8,
}

impl Slot<'_> {
    fn write_reset(&mut self) {
        *self.reward = 0.0;
        *self.terminated = false;
        *self.truncated = false;
        self.terms.fill(0.0);
        *self.reset = true;
        if let Some(s) = self.env.sample() {
            self.factors.copy_from_slice(&s.factors);
        }
        *self.end = EndReason::Running as u8;
        *self.needs_reset = false;
    }

    /// A reset whose run-up diverged (see the module docs); `obs` already holds the last valid
    /// observation.
    fn write_failed_reset(&mut self) {
        *self.reward = 0.0;
        *self.terminated = false;
        *self.truncated = true;
        self.terms.fill(0.0);
        *self.reset = false;
        *self.end = EndReason::Diverged as u8;
        *self.needs_reset = true;
    }

    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<()> {
        match self.env.reset(seed, options, self.obs) {
            Ok(()) => {
                self.write_reset();
                Ok(())
            }
            Err(SimError::Diverged { .. }) => {
                self.write_failed_reset();
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    fn run(&mut self, seed: Option<Option<u64>>, options: &ResetOptions) {
        *self.error = None;
        let result = match seed {
            // Reset requested by the caller (seed or no seed).
            Some(seed) => self.reset(seed, options),
            None if *self.needs_reset => self.reset(None, &ResetOptions::default()),
            None => {
                let a = [self.action[0], self.action[1]];
                self.env.step(a, self.obs).map(|r| {
                    *self.reward = r.reward;
                    *self.terminated = r.terminated;
                    *self.truncated = r.truncated;
                    self.terms.copy_from_slice(&self.env.reward_terms());
                    *self.reset = false;
                    *self.end = r.end as u8;
                    *self.needs_reset = r.terminated || r.truncated;
                })
            }
        };
        if let Err(e) = result {
            *self.error = Some(e);
        }
    }
}

impl VectorEnv {
    /// `num_envs` sub-environments of `config`, stepped on `threads` workers (None: one per
    /// available core).
    pub fn new(config: EnvConfig, num_envs: usize, threads: Option<usize>) -> Result<Self> {
        config.validate()?;
        if num_envs == 0 {
            return Err(SimError::invalid("num_envs", 0, "must be >= 1"));
        }
        let threads = match threads {
            Some(0) => return Err(SimError::invalid("threads", 0, "must be >= 1")),
            Some(n) => n,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SimError::invalid("threads", threads, e.to_string()))?;
        let layout = Arc::new(ObservationLayout::new(&config));
        let config = Arc::new(config);
        let nominals = Arc::new(NominalCache::default());
        let envs = (0..num_envs)
            .map(|_| Env::with_shared(config.clone(), layout.clone(), nominals.clone()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            envs,
            needs_reset: vec![false; num_envs],
            errors: vec![None; num_envs],
            layout,
            pool,
        })
    }

    /// Number of sub-environments.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Worker threads.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Observation length of one sub-environment.
    pub fn obs_dim(&self) -> usize {
        self.layout.dim()
    }

    /// The observation layout.
    pub fn layout(&self) -> &ObservationLayout {
        &self.layout
    }

    /// Sub-environment `i`.
    pub fn env(&self, i: usize) -> &Env {
        &self.envs[i]
    }

    /// Whether sub-environment `i` resets at the next [`VectorEnv::step`].
    pub fn needs_reset(&self, i: usize) -> bool {
        self.needs_reset[i]
    }

    fn run(
        &mut self,
        seeds: Option<&[Option<u64>]>,
        mask: Option<&[bool]>,
        options: &ResetOptions,
        actions: &[f32],
        buf: &mut VectorBuffers<'_>,
    ) -> Result<()> {
        let n = self.envs.len();
        let dim = self.layout.dim();
        buf.check(n, dim)?;
        let slots: Vec<Slot<'_>> = self
            .envs
            .iter_mut()
            .zip(self.needs_reset.iter_mut())
            .zip(self.errors.iter_mut())
            .zip(actions.chunks(2))
            .zip(buf.obs.chunks_mut(dim))
            .zip(buf.reward.iter_mut())
            .zip(buf.terminated.iter_mut())
            .zip(buf.truncated.iter_mut())
            .zip(buf.terms.chunks_mut(NUM_TERMS))
            .zip(buf.reset.iter_mut())
            .zip(buf.factors.chunks_mut(NUM_FACTORS))
            .zip(buf.end.iter_mut())
            .map(
                |(
                    (
                        (
                            (
                                (
                                    (
                                        (((((env, needs_reset), error), action), obs), reward),
                                        terminated,
                                    ),
                                    truncated,
                                ),
                                terms,
                            ),
                            reset,
                        ),
                        factors,
                    ),
                    end,
                )| Slot {
                    env,
                    needs_reset,
                    error,
                    action,
                    obs,
                    reward,
                    terminated,
                    truncated,
                    terms,
                    reset,
                    factors,
                    end,
                },
            )
            .collect();
        let mut slots = slots;
        self.pool.install(|| {
            slots.par_iter_mut().enumerate().for_each(|(i, slot)| {
                let seed = match (seeds, mask) {
                    (None, _) => None,
                    (Some(_), Some(m)) if !m[i] => {
                        // Not reset: report the current state unchanged.
                        *slot.reset = false;
                        *slot.reward = 0.0;
                        *slot.terminated = false;
                        *slot.truncated = false;
                        slot.terms.fill(0.0);
                        *slot.end = EndReason::Running as u8;
                        *slot.error = None;
                        return;
                    }
                    (Some(s), _) => Some(s[i]),
                };
                slot.run(seed, options);
            })
        });
        drop(slots);
        match self.errors.iter().position(Option::is_some) {
            Some(i) => {
                let e = self.errors[i].take().expect("found above");
                Err(match e {
                    SimError::InvalidValue {
                        field,
                        value,
                        reason,
                    } => SimError::InvalidValue {
                        field: format!("sub-environment {i}: {field}"),
                        value,
                        reason,
                    },
                    other => other,
                })
            }
            None => Ok(()),
        }
    }

    /// Resets the sub-environments (those with `mask[i]`, or all) with `seeds[i]` (None: continue
    /// the stream) and `options`, writing their first observations and factor values. Masked-out
    /// sub-environments keep their state and report `reset = false` (their `obs` rows are left
    /// as they were in the buffer).
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
        options: &ResetOptions,
        mask: Option<&[bool]>,
        buf: &mut VectorBuffers<'_>,
    ) -> Result<()> {
        let n = self.envs.len();
        if seeds.len() != n {
            return Err(SimError::invalid(
                "seeds",
                format!("{} seeds", seeds.len()),
                format!("must have one per sub-environment ({n})"),
            ));
        }
        if let Some(m) = mask {
            if m.len() != n {
                return Err(SimError::invalid(
                    "reset_mask",
                    format!("{} entries", m.len()),
                    format!("must have one per sub-environment ({n})"),
                ));
            }
        }
        options.validate()?;
        let zeros = vec![0f32; 2 * n];
        self.run(Some(seeds), mask, options, &zeros, buf)
    }

    /// Steps every sub-environment once with its row of `actions` (N x 2), autoresetting those
    /// whose previous step ended (see the module docs). All actions are checked (finite)
    /// before any sub-environment moves. A divergence truncates only its sub-environment (module
    /// docs); on another error in one sub-environment the others have still stepped and the
    /// first error, by index, is returned.
    pub fn step(&mut self, actions: &[f32], buf: &mut VectorBuffers<'_>) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != 2 * n {
            return Err(SimError::invalid(
                "actions",
                format!("{} values", actions.len()),
                format!("must have shape ({n}, 2)"),
            ));
        }
        check_action_values(actions, |k| format!("actions[{}, {}]", k / 2, k % 2))?;
        for (i, e) in self.envs.iter().enumerate() {
            if e.sample().is_none() {
                return Err(SimError::invalid(
                    "step",
                    format!("sub-environment {i} before its first reset"),
                    "call reset() first",
                ));
            }
        }
        self.run(None, None, &ResetOptions::default(), actions, buf)
    }
}
