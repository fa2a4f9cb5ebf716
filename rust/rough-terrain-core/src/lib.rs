//! # rough-terrain-core
//!
//! The pure-Rust simulator behind `rough_terrain_env`: the 15-DOF lumped model of a 1/10-scale
//! high-speed mobile robot on rigid rough terrain from D. Golda's MIT thesis *Modeling and
//! Analysis of High-Speed Mobile Robots Operating on Rough Terrain*.
//!
//! Modules are named after the physics they hold:
//! - [`params`]: the robot's parameter set (Table 3.1, Appendix A), the one source of truth;
//! - [`terrain`]: heightfields, fractal midpoint displacement (section 2.3.2), spectral
//!   fractional-Brownian surfaces, the validation obstacles, and wheel-terrain contact;
//! - [`tire`]: the Magic Formula tire (section 2.3.1);
//! - [`actuators`]: steering servo and Ackermann linkage, DC motor drive and brakes;
//! - `sensors`: the accelerometer and logger chain (Tables A.6, A.7), crate-private;
//! - [`vehicle`]: the 15-DOF equations of motion, integrator and [`vehicle::Simulator`];
//! - [`maneuvers`]: braking, turning and obstacle traversal (chapters 3 and 4);
//! - [`closed_form`]: the analytic stopping distance (Appendix B.2), derived again;
//! - [`randomization`]: the Table 4.1 factors and the input distributions of sections 4.3-4.4,
//!   for the environments' domain randomisation and the studies;
//! - [`env`](mod@env): reinforcement-learning tasks, observations, vector stepping;
//! - [`batch`]: many independent runs over all cores, in input order;
//! - [`outcome_bands`]: maneuver outcome bands from a snapshot under parameter samples (the planner's
//!   "trajectory band");
//! - [`unmodelled`]: the library of unmodelled effects (switchable model extensions a real
//!   robot has and the nominal model lacks) and its registry;
//! - [`validation`]: simulation against closed forms, for tests and the command line;
//! - [`metrics`]: trace-comparison metrics of the sim-to-real diagnosis (ISO/TS 18571's
//!   time-warping path);
//! - [`throughput`]: whole-simulator speed, for `rough-terrain bench`.
//!
//! The crate has no Python in it; `rough-terrain-py` wraps it.
//!
//! # Dependency order
//!
//! A module uses only the modules of earlier lines, never one of its own line or a later one
//! (the unit test `layering` checks every `crate::` path in `src/` against this list):
//!
//! 1. `error`
//! 2. `params`, `metrics`
//! 3. `numerics`, `unmodelled`: fast elementary functions, random draws, the stiff-term split,
//!    angle wrapping; the unmodelled effects' registry and laws
//! 4. `terrain`, `tire`, `actuators`, `sensors`, `closed_form`, `randomization`
//! 5. `vehicle`
//! 6. `maneuvers`
//! 7. `batch`, `validation`, `throughput`
//! 8. `outcome_bands`
//! 9. `env`
#![warn(missing_docs)]
// Guards are written `!(x > 0.0)` on purpose: NaN must take the guarded branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod actuators;
pub mod batch;
pub mod closed_form;
pub mod env;
pub mod error;
pub mod maneuvers;
pub mod metrics;
mod numerics;
pub mod outcome_bands;
pub mod params;
pub mod randomization;
mod sensors;
pub mod terrain;
pub mod throughput;
pub mod tire;
pub mod unmodelled;
pub mod validation;
pub mod vehicle;

pub use error::{Result, SimError};
pub use params::RobotParams;

#[cfg(test)]
mod layering {
    //! Checks the dependency order of the crate docs against the sources.

    use std::collections::BTreeMap;
    use std::path::Path;

    /// Module name -> line of the "Dependency order" list in this file's docs.
    fn layers() -> BTreeMap<String, usize> {
        let docs = include_str!("lib.rs");
        let section = docs
            .split("//! # Dependency order")
            .nth(1)
            .expect("lib.rs has a dependency-order section");
        let mut out = BTreeMap::new();
        for line in section.lines().skip(1).take_while(|l| l.starts_with("//!")) {
            let text = line.trim_start_matches("//!").trim();
            let Some((num, rest)) = text.split_once(". ") else {
                continue;
            };
            let Ok(layer) = num.parse::<usize>() else {
                continue;
            };
            // The names are the backticked words before an optional ':' comment.
            let names = rest.split(':').next().unwrap_or("");
            for name in names.split(',') {
                let name = name.trim().trim_matches('`');
                assert!(!name.is_empty(), "empty name in line {layer}");
                assert!(out.insert(name.to_owned(), layer).is_none(), "{name} twice");
            }
        }
        out
    }

    fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("src is readable") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                rust_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }

    /// The `crate::name` paths of a source text outside comments.
    fn crate_paths(text: &str) -> Vec<String> {
        let mut out = Vec::new();
        for line in text.lines() {
            let code = line.split("//").next().unwrap_or("");
            let mut rest = code;
            while let Some(i) = rest.find("crate::") {
                let before = rest[..i].chars().next_back();
                rest = &rest[i + "crate::".len()..];
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    continue; // e.g. `rough_terrain_crate::`
                }
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                out.push(name);
            }
        }
        out
    }

    #[test]
    fn every_crate_path_points_to_an_earlier_line() {
        let layers = layers();
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let mut checked = 0;
        let mut errors = Vec::new();
        for file in &files {
            let rel = file.strip_prefix(&src).expect("under src");
            let first = rel.components().next().expect("a component");
            let module = Path::new(first.as_os_str())
                .file_stem()
                .expect("a name")
                .to_string_lossy()
                .into_owned();
            if module == "lib" {
                continue;
            }
            let Some(&own) = layers.get(&module) else {
                errors.push(format!(
                    "module `{module}` is missing from the dependency order"
                ));
                continue;
            };
            let text = std::fs::read_to_string(file).expect("readable");
            for used in crate_paths(&text) {
                checked += 1;
                if used == module || ["Result", "SimError", "RobotParams"].contains(&used.as_str())
                {
                    continue;
                }
                match layers.get(&used) {
                    Some(&l) if l < own => {}
                    Some(&l) => errors.push(format!(
                        "{}: `{module}` (line {own}) uses `crate::{used}` (line {l})",
                        rel.display()
                    )),
                    None => errors.push(format!(
                        "{}: `crate::{used}` is not in the dependency order",
                        rel.display()
                    )),
                }
            }
        }
        assert!(checked > 100, "only {checked} paths found");
        assert!(errors.is_empty(), "{}", errors.join("\n"));
    }
}
