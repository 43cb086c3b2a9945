//! Fits a GNG on a `.npy` file (float32, little-endian, C order, shape (N, D)) and prints the
//! training time and quality metrics as one JSON line, to compare with
//! `bench/peers/mdp_vs_templar.py` on the same file.
//!
//! `cargo run --release -p gng --example fit_npy -- DATA.npy [--max-nodes 600] [--epochs 3]
//!  [--seed 1] [--eps-b 0.05] [--eps-n 0.0006] [--lambda 100] [--max-age 50]`

use std::process::ExitCode;
use std::time::Instant;

use gng::{GngParams, Samples, metrics};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Reads a version 1-3 `.npy` holding a 2-D little-endian float32 C-order array.
fn read_npy(path: &str) -> Result<(Vec<f32>, usize), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let bad = |why: &str| format!("{path}: not a supported .npy file: {why}");
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("missing the \\x93NUMPY magic"));
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(&format!("format version {v}"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or_else(|| bad("truncated header"))?;
    let header = std::str::from_utf8(header).map_err(|_| bad("header is not text"))?;
    let field = |name: &str| -> Result<&str, String> {
        let key = format!("'{name}':");
        let at = header
            .find(&key)
            .ok_or_else(|| bad(&format!("no '{name}' in header")))?;
        Ok(header[at + key.len()..].trim_start())
    };
    if !field("descr")?.starts_with("'<f4'") {
        return Err(bad("dtype is not '<f4' (little-endian float32)"));
    }
    if !field("fortran_order")?.starts_with("False") {
        return Err(bad("fortran_order is True (need C order)"));
    }
    let shape = field("shape")?;
    let close = shape.find(')').ok_or_else(|| bad("unterminated shape"))?;
    let dims: Vec<usize> = shape[1..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| bad("shape is not integers")))
        .collect::<Result<_, _>>()?;
    let [rows, dim] = dims[..] else {
        return Err(bad(&format!("shape {dims:?} is not 2-D")));
    };
    let body = &bytes[start + header_len..];
    if body.len() != rows * dim * 4 {
        return Err(bad(&format!(
            "{} data bytes for shape ({rows}, {dim})",
            body.len()
        )));
    }
    let data = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((data, dim))
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: fit_npy DATA.npy [--max-nodes N] [--epochs E] ...")?;
    let mut params = GngParams::new().max_epochs(3);
    let mut seed = 1u64;
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let bad = |_: std::num::ParseIntError| format!("{flag}: cannot parse {value:?}");
        let badf = |_: std::num::ParseFloatError| format!("{flag}: cannot parse {value:?}");
        params = match flag.as_str() {
            "--max-nodes" => params.max_nodes(value.parse().map_err(bad)?),
            "--epochs" => params.max_epochs(value.parse().map_err(bad)?),
            "--lambda" => params.lambda(value.parse().map_err(bad)?),
            "--max-age" => params.max_edge_age(value.parse().map_err(bad)?),
            "--eps-b" => params.eps_b(value.parse().map_err(badf)?),
            "--eps-n" => params.eps_n(value.parse().map_err(badf)?),
            "--seed" => {
                seed = value.parse().map_err(bad)?;
                params
            }
            other => return Err(format!("unknown flag {other}")),
        };
    }
    let params = params.check().map_err(|e| e.to_string())?;
    let (data, dim) = read_npy(&path)?;
    let samples = Samples::new(&data, dim).map_err(|e| format!("{path}: {e}"))?;
    let start = Instant::now();
    let model = params
        .fit(&samples, &mut ChaCha8Rng::seed_from_u64(seed))
        .map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    let report = serde_json::json!({
        "implementation": "templar-gng",
        "samples": samples.len(),
        "dim": dim,
        "epochs": params.max_epochs(),
        "time_s": seconds,
        "samples_per_s": model.samples_seen() as f64 / seconds,
        "quantisation_error": metrics::quantisation_error(&model, &samples),
        "mean_squared_error": metrics::mean_squared_error(&model, &samples),
        "topographic_error": metrics::topographic_error(&model, &samples),
        "nodes": model.len(),
        "edges": model.edge_count(),
        "params": params,
    });
    println!("{report}");
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fit_npy: {e}");
            ExitCode::FAILURE
        }
    }
}
