//! Training: Fritzke's (1995) Growing Neural Gas rules, with a layout built for speed.
//!
//! Units live in a dense unit-major `Vec<f32>` so the two-nearest search is one linear scan; a
//! removed unit is replaced by the last one (swap-remove), which keeps the array dense and the
//! indices `0..n` (the neighbours of the moved unit are renamed, a rare event). Edges are ids into
//! an age array with a free list, each unit holding `(neighbour, edge id)` pairs, so aging the
//! winner's edges touches one array. The global error decay `E <- d E` after every sample is
//! applied lazily: stored errors are `E / g` with `g = d^t`; adding `x` to `E` adds `x / g`, and
//! before `g` underflows every error is multiplied by `g` and `g` reset to 1. Nothing is
//! allocated per sample.

use rand::Rng;
use rand::seq::SliceRandom;

use crate::errors::GngError;
use crate::hyperparams::GngValidParams;
use crate::model::{Edge, GngModel, two_nearest_in};
use crate::samples::Samples;

/// Renormalise the lazy decay factor below this (f64 keeps ~1e-308; errors are added as
/// `x / g`, so leave head-room).
const GAIN_FLOOR: f64 = 1e-150;

struct Network {
    dim: usize,
    weights: Vec<f32>,
    errors: Vec<f64>,
    gain: f64,
    adjacency: Vec<Vec<(u32, u32)>>,
    ages: Vec<u32>,
    free_edges: Vec<u32>,
    samples_seen: u64,
    isolated: Vec<usize>,
}

impl Network {
    fn start(data: &Samples, rng: &mut impl Rng) -> Self {
        let n = data.len();
        let first = rng.random_range(0..n);
        let mut second = rng.random_range(0..n);
        if n > 1 && second == first {
            second = (first + 1 + rng.random_range(0..n - 1)) % n;
        }
        let mut weights = data.row(first).to_vec();
        weights.extend_from_slice(data.row(second));
        Self {
            dim: data.dim(),
            weights,
            errors: vec![0.0; 2],
            gain: 1.0,
            adjacency: vec![Vec::new(); 2],
            ages: Vec::new(),
            free_edges: Vec::new(),
            samples_seen: 0,
            isolated: Vec::new(),
        }
    }

    fn from_model(model: &GngModel) -> Self {
        let mut net = Self {
            dim: model.dim,
            weights: model.weights.clone(),
            errors: model.errors.clone(),
            gain: 1.0,
            adjacency: vec![Vec::new(); model.len()],
            ages: Vec::with_capacity(model.edges.len()),
            free_edges: Vec::new(),
            samples_seen: model.samples_seen,
            isolated: Vec::new(),
        };
        for e in &model.edges {
            let id = net.add_edge(e.a, e.b);
            net.ages[id as usize] = e.age;
        }
        net
    }

    fn into_model(self) -> GngModel {
        let mut edges = Vec::with_capacity(self.ages.len() - self.free_edges.len());
        for (a, list) in self.adjacency.iter().enumerate() {
            for &(b, id) in list {
                if (b as usize) > a {
                    edges.push(Edge {
                        a,
                        b: b as usize,
                        age: self.ages[id as usize],
                    });
                }
            }
        }
        edges.sort_by_key(|e| (e.a, e.b));
        let mut neighbours: Vec<Vec<usize>> = self
            .adjacency
            .iter()
            .map(|l| l.iter().map(|&(b, _)| b as usize).collect())
            .collect();
        for n in &mut neighbours {
            n.sort_unstable();
        }
        let gain = self.gain;
        GngModel {
            dim: self.dim,
            weights: self.weights,
            errors: self.errors.into_iter().map(|e| e * gain).collect(),
            edges,
            neighbours,
            samples_seen: self.samples_seen,
        }
    }

    fn len(&self) -> usize {
        self.errors.len()
    }

    fn add_edge(&mut self, a: usize, b: usize) -> u32 {
        let id = match self.free_edges.pop() {
            Some(id) => {
                self.ages[id as usize] = 0;
                id
            }
            None => {
                self.ages.push(0);
                (self.ages.len() - 1) as u32
            }
        };
        self.adjacency[a].push((b as u32, id));
        self.adjacency[b].push((a as u32, id));
        id
    }

    /// Removes edge `id` from `unit`'s list only (the caller handles the other end).
    fn unlink(&mut self, unit: usize, id: u32) {
        let list = &mut self.adjacency[unit];
        if let Some(k) = list.iter().position(|&(_, e)| e == id) {
            list.swap_remove(k);
        }
    }

    /// Removes a unit that has no edges by moving the last unit into its slot.
    fn remove_isolated_unit(&mut self, i: usize) {
        let last = self.len() - 1;
        if i != last {
            let dim = self.dim;
            self.weights
                .copy_within(last * dim..(last + 1) * dim, i * dim);
            self.errors[i] = self.errors[last];
            self.adjacency.swap(i, last);
            for k in 0..self.adjacency[i].len() {
                let (nb, id) = self.adjacency[i][k];
                for entry in self.adjacency[nb as usize].iter_mut() {
                    if entry.1 == id {
                        entry.0 = i as u32;
                    }
                }
            }
        }
        self.weights.truncate(last * self.dim);
        self.errors.truncate(last);
        self.adjacency.truncate(last);
    }

    /// One adaptation step on sample `x`; returns the winner's squared distance before moving.
    fn step(&mut self, p: &GngValidParams, x: &[f32]) -> f32 {
        let dim = self.dim;
        let (s1, d1, s2, _) = two_nearest_in(&self.weights, dim, x);

        for &(_, id) in &self.adjacency[s1] {
            self.ages[id as usize] += 1;
        }
        self.errors[s1] += f64::from(d1) / self.gain;

        move_toward(&mut self.weights[s1 * dim..(s1 + 1) * dim], x, p.eps_b);
        if p.eps_n > 0.0 {
            for &(nb, _) in &self.adjacency[s1] {
                let nb = nb as usize;
                move_toward(&mut self.weights[nb * dim..(nb + 1) * dim], x, p.eps_n);
            }
        }

        match self.adjacency[s1]
            .iter()
            .find(|&&(nb, _)| nb as usize == s2)
        {
            Some(&(_, id)) => self.ages[id as usize] = 0,
            None => {
                self.add_edge(s1, s2);
            }
        }

        // Only the winner's edges aged, so only they can have expired.
        let mut k = 0;
        while k < self.adjacency[s1].len() {
            let (nb, id) = self.adjacency[s1][k];
            if self.ages[id as usize] > p.max_edge_age {
                self.adjacency[s1].swap_remove(k);
                self.unlink(nb as usize, id);
                self.free_edges.push(id);
                if self.adjacency[nb as usize].is_empty() {
                    self.isolated.push(nb as usize);
                }
            } else {
                k += 1;
            }
        }
        if !self.isolated.is_empty() {
            // Highest index first, so a swap-remove never moves a unit still to be removed.
            self.isolated.sort_unstable_by(|a, b| b.cmp(a));
            for k in 0..self.isolated.len() {
                let unit = self.isolated[k];
                self.remove_isolated_unit(unit);
            }
            self.isolated.clear();
        }

        self.samples_seen += 1;
        if self.samples_seen.is_multiple_of(p.lambda as u64) && self.len() < p.max_nodes {
            self.insert(p);
        }

        self.gain *= f64::from(p.error_decay);
        if self.gain < GAIN_FLOOR {
            let gain = self.gain;
            self.errors.iter_mut().for_each(|e| *e *= gain);
            self.gain = 1.0;
        }
        d1
    }

    /// Inserts a unit halfway between the unit of largest error and its neighbour of largest
    /// error (ties: lowest index).
    fn insert(&mut self, p: &GngValidParams) {
        let Some(q) = argmax(self.errors.iter().copied().enumerate()) else {
            return;
        };
        let Some(f) = argmax(
            self.adjacency[q]
                .iter()
                .map(|&(nb, _)| (nb as usize, self.errors[nb as usize])),
        ) else {
            return;
        };
        let dim = self.dim;
        let r = self.len();
        for k in 0..dim {
            let mid = 0.5 * (self.weights[q * dim + k] + self.weights[f * dim + k]);
            self.weights.push(mid);
        }
        self.adjacency.push(Vec::new());
        if let Some(&(_, id)) = self.adjacency[q].iter().find(|&&(nb, _)| nb as usize == f) {
            self.unlink(q, id);
            self.unlink(f, id);
            self.free_edges.push(id);
        }
        self.add_edge(q, r);
        self.add_edge(r, f);
        let alpha = f64::from(p.alpha);
        self.errors[q] *= alpha;
        self.errors[f] *= alpha;
        self.errors.push(self.errors[q]);
    }

    fn train(&mut self, p: &GngValidParams, data: &Samples, rng: &mut impl Rng) {
        let mut order: Vec<u32> = (0..data.len() as u32).collect();
        self.weights
            .reserve(p.max_nodes.saturating_sub(self.len()) * self.dim);
        for _ in 0..p.max_epochs {
            order.shuffle(rng);
            let mut distance_sum = 0.0f64;
            for &i in &order {
                let d1 = self.step(p, data.row(i as usize));
                distance_sum += f64::from(d1.sqrt());
            }
            if let Some(target) = p.target_quantisation_error
                && distance_sum / data.len() as f64 <= f64::from(target)
            {
                break;
            }
        }
    }
}

#[inline]
fn move_toward(w: &mut [f32], x: &[f32], rate: f32) {
    for (wi, xi) in w.iter_mut().zip(x) {
        *wi += rate * (xi - *wi);
    }
}

/// Index of the largest value (first on ties), `None` when empty.
fn argmax(values: impl Iterator<Item = (usize, f64)>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in values {
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

impl GngValidParams {
    /// Trains a new network on `data`: two units at distinct random samples, then
    /// `max_epochs` passes in seeded shuffled orders (or until the target quantisation error).
    pub fn fit(&self, data: &Samples, rng: &mut impl Rng) -> Result<GngModel, GngError> {
        let mut net = Network::start(data, rng);
        net.train(self, data, rng);
        Ok(net.into_model())
    }
}

impl GngModel {
    /// Continues training on `data` (lifelong learning): units, edges, ages and errors carry
    /// over, new units are inserted up to `params.max_nodes()`.
    pub fn partial_fit(
        &mut self,
        params: &GngValidParams,
        data: &Samples,
        rng: &mut impl Rng,
    ) -> Result<(), GngError> {
        if data.dim() != self.dim {
            return Err(GngError::DimensionMismatch {
                model: self.dim,
                data: data.dim(),
            });
        }
        let mut net = Network::from_model(self);
        net.train(params, data, rng);
        *self = net.into_model();
        Ok(())
    }
}
