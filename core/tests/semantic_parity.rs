//! The tract runtime against PyTorch: fixed inputs and noise from
//! `models/fixtures/tiny/parity.json` (written by `models/training/parity.py`), through
//! both graph layouts.
//!
//! Tolerances: the context within 1e-4 and the normalized actions within 1e-3 (absolute).
//! PyTorch and onnxruntime agree to 3e-6 on these graphs; tract reorders float sums in its
//! optimized kernels, and ten denoising steps with clipping amplify single-ulp differences
//! by at most a few hundred. The candidates in metres then differ by under 1e-3 x 3.75 x 8
//! x 0.05 = 1.5 mm.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use semgeonav_core::semantic::SemanticError;
use semgeonav_core::semantic::nomad::NomadModel;
use semgeonav_core::semantic::sampler::NoiseSource;

use common::fixture_dir;

struct Replay {
    values: Vec<f32>,
    at: usize,
}

impl NoiseSource for Replay {
    fn fill(&mut self, out: &mut [f32]) {
        for o in out {
            *o = self.values[self.at];
            self.at += 1;
        }
    }
}

fn floats(v: &serde_json::Value, key: &str) -> Vec<f32> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key}"))
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

fn load(layout: &str) -> NomadModel {
    common::load_fixture(layout)
}

#[test]
fn tract_matches_pytorch_on_both_layouts() {
    let text = std::fs::read_to_string(fixture_dir().join("parity.json")).unwrap();
    let fx: serde_json::Value = serde_json::from_str(&text).unwrap();
    let obs = floats(&fx, "obs_img");
    let goal = floats(&fx, "goal_img");
    let want_ctx = floats(&fx, "context");
    let want_actions = floats(&fx, "normalized_actions");
    let want_m = floats(&fx, "candidates_m");
    let mut noise = floats(&fx, "noise_init");
    noise.extend(floats(&fx, "noise_steps"));
    for layout in ["nomad3", "split"] {
        let mut model = load(layout);
        let ctx = model.context(&obs, &goal).unwrap();
        let ctx_err = ctx
            .iter()
            .zip(&want_ctx)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(ctx_err < 1e-4, "{layout}: context differs by {ctx_err}");
        let dist = model.distance(&ctx).unwrap();
        assert!((f64::from(dist) - fx["distance"].as_f64().unwrap()).abs() < 1e-4);
        let mut replay = Replay {
            values: noise.clone(),
            at: 0,
        };
        let actions = model.normalized_actions(&ctx, &mut replay).unwrap();
        let a_err = actions
            .iter()
            .zip(&want_actions)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(a_err < 1e-3, "{layout}: actions differ by {a_err}");
        let mut replay = Replay {
            values: noise.clone(),
            at: 0,
        };
        let cands = model.candidates(&ctx, &mut replay).unwrap();
        assert_eq!(cands.len(), 8);
        let flat: Vec<f64> = cands.iter().flatten().flat_map(|p| [p.x, p.y]).collect();
        let m_err = flat
            .iter()
            .zip(&want_m)
            .map(|(a, b)| (a - f64::from(*b)).abs())
            .fold(0.0, f64::max);
        assert!(m_err < 2e-3, "{layout}: candidates differ by {m_err} m");
        eprintln!(
            "{layout}: |tract - torch| context {ctx_err:.1e}, actions {a_err:.1e}, candidates {m_err:.1e} m"
        );
    }
}

#[test]
fn split_layout_reuses_cached_frame_encodings() {
    let text = std::fs::read_to_string(fixture_dir().join("parity.json")).unwrap();
    let fx: serde_json::Value = serde_json::from_str(&text).unwrap();
    let obs = floats(&fx, "obs_img");
    let goal = floats(&fx, "goal_img");
    let mut model = load("split");
    let first = model.context(&obs, &goal).unwrap();
    // The same stack again (all frames cached) gives the same context.
    let again = model.context(&obs, &goal).unwrap();
    assert_eq!(first, again);
}

#[test]
fn bad_model_directories_are_clear_errors() {
    let dir = fixture_dir().join("nomad3");
    let toml = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    // A missing graph.
    let err = NomadModel::load(
        &toml,
        |name| Err(SemanticError::Model(format!("{name}: missing"))),
        8,
    )
    .unwrap_err();
    assert!(err.to_string().contains("encoder.onnx"), "{err}");
    // A corrupt graph.
    let err = NomadModel::load(&toml, |_| Ok(b"not onnx".to_vec()), 8).unwrap_err();
    assert!(
        err.to_string().contains("not a readable ONNX graph"),
        "{err}"
    );
    // The noise graph where the encoder should be: wrong input names.
    let err = NomadModel::load(
        &toml,
        |name| {
            let file = if name == "encoder.onnx" {
                "noise_pred.onnx"
            } else {
                name
            };
            std::fs::read(dir.join(file)).map_err(|e| SemanticError::Model(e.to_string()))
        },
        8,
    )
    .unwrap_err();
    assert!(err.to_string().contains("expects"), "{err}");
    // model.toml that disagrees with the graphs (wrong encoding size).
    let bad = toml.replace("encoding_size = 32", "encoding_size = 48");
    let err = NomadModel::load(
        &bad,
        |name| std::fs::read(dir.join(name)).map_err(|e| SemanticError::Model(e.to_string())),
        8,
    )
    .unwrap_err();
    assert!(err.to_string().contains("does not fit"), "{err}");
    // Wrong input sizes at run time.
    let mut model = load("nomad3");
    assert!(matches!(
        model.context(&[0.0; 10], &[0.0; 3]),
        Err(SemanticError::Shape(_))
    ));
}
