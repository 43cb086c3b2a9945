//! [`train_library`]: instances -> start pools -> [`train_pairs`] -> joint evidence.

use std::time::Instant;

use rand::Rng;
use rayon::prelude::*;

use super::{
    Domain, Population, Progress, RolloutTask, Stage, StartPools, TrainError, TrainParams, Trained,
    TrainingTimes, VisitCounting, purpose, run_rollouts, settle_untried, task_stream,
};
use crate::capability::{Capability, CapabilityEvaluation, Infeasible};
use crate::complex::{JointEvidence, TransitionModel};
use crate::context::{ContextSet, DomainMismatch};
use crate::library::CapabilityLibrary;
use crate::policy::{ModelBased, PolicyLearner, TabularPolicy, evaluate, evaluate_greedy};
use crate::robustness::Robustness;
use crate::seed::stream;

/// Generates `count` instances of `population`, in parallel, in index order.
pub fn instances<D: Domain>(
    domain: &D,
    population: Population,
    count: usize,
) -> Result<Vec<D::Instance>, TrainError> {
    (0..count)
        .into_par_iter()
        .map(|index| {
            domain
                .instance(population, index)
                .map_err(|e| TrainError::Instance {
                    population,
                    index,
                    source: Box::new(e),
                })
        })
        .collect()
}

/// Learns the library of `contexts` (the perception stage's) in the training and robustness
/// instances of `domain` its [`Domain::params`] count.
pub fn train_library<D: Domain>(
    domain: &D,
    contexts: &ContextSet,
    progress: &dyn Progress,
) -> Result<Trained, TrainError> {
    let params = &domain.params();
    params.check()?;
    let clock = Instant::now();
    let training = instances(domain, Population::Training, params.training_instances)?;
    let robustness = instances(domain, Population::Robustness, params.robustness_instances)?;
    let elapsed = clock.elapsed().as_secs_f64();
    let mut trained = train_in_instances(domain, contexts, training, robustness, progress)?;
    trained.times.starts += elapsed;
    Ok(trained)
}

/// Checks that `contexts` fit `domain` ([`ContextSet::check_fit`]).
fn check_fit<D: Domain>(domain: &D, contexts: &ContextSet) -> Result<(), DomainMismatch> {
    contexts.check_fit(
        D::ACTIONS,
        D::PREDICATE_NAMES.len(),
        domain.observation_dim(),
    )
}

/// [`train_library`] in given instances (hand-built ones in tests).
pub fn train_in_instances<D: Domain>(
    domain: &D,
    contexts: &ContextSet,
    training: Vec<D::Instance>,
    robustness: Vec<D::Instance>,
    progress: &dyn Progress,
) -> Result<Trained, TrainError> {
    let params = &domain.params();
    params.check()?;
    check_fit(domain, contexts)?;
    let mut times = TrainingTimes::default();

    let clock = Instant::now();
    progress.stage(Stage::Starts, (training.len() + robustness.len()) as u64);
    let per = params.starts_per_instance;
    let train_pools = StartPools::sample(domain, contexts, training, per, progress)?;
    let fresh_pools = StartPools::sample(domain, contexts, robustness, per, progress)?;
    times.starts = clock.elapsed().as_secs_f64();

    let all: Vec<usize> = (0..contexts.len()).collect();
    let pairs = train_pairs(
        domain,
        params,
        contexts,
        &all,
        &train_pools,
        &fresh_pools,
        progress,
        &mut times,
    )?;

    let mut provenance = domain.provenance();
    if let Some(map) = provenance.as_object_mut() {
        map.insert("reward".into(), serde_json::json!(domain.reward()));
        map.insert(
            "counts".into(),
            serde_json::json!({
                "training_worlds": train_pools.instances.len(),
                "robustness_worlds": fresh_pools.instances.len(),
                "training_starts": train_pools.counts(),
                "robustness_starts": fresh_pools.counts(),
            }),
        );
    }
    let names = D::PREDICATE_NAMES.iter().map(|s| s.to_string()).collect();
    let mut library = CapabilityLibrary::new(provenance, contexts.clone(), names);
    library.joint_rule = params.joint_rule;
    let mut transitions = TransitionModel::new(contexts.len() + 1, 0.0);
    for (capability, ends) in pairs.capabilities.into_iter().zip(pairs.ends) {
        let context = capability.context;
        let id = library.capabilities.insert(capability)?;
        for end in ends {
            transitions.record(context, &[id], end);
        }
    }
    for infeasible in pairs.infeasible {
        library.capabilities.mark_infeasible(infeasible);
    }

    // Joint evidence of the pairs of predicates that may hold together, on each landmark.
    let clock = Instant::now();
    let capabilities = library.capabilities.capabilities();
    let mut candidates = Vec::new();
    for l in 0..contexts.len() {
        for [p, q] in domain.predicate_pairs() {
            if let (Some(a), Some(b)) = (
                library.capabilities.find(l, p),
                library.capabilities.find(l, q),
            ) {
                candidates.push((l, a.min(b), a.max(b)));
            }
        }
    }
    progress.stage(Stage::Joint, candidates.len() as u64);
    let joint: Vec<(Robustness, Vec<usize>)> = candidates
        .par_iter()
        .enumerate()
        .map(|(index, &(l, a, b))| {
            let (ca, cb) = (&capabilities[a], &capabilities[b]);
            let index = index as u64;
            let mut task = RolloutTask::new(
                domain,
                contexts,
                &train_pools,
                l,
                vec![ca.predicate, cb.predicate],
                task_stream(params.seed, purpose::JOINT, index),
            );
            let mut rng = stream(params.seed, index, purpose::JOINT);
            let result = run_rollouts(
                &mut task,
                &[&ca.policy, &cb.policy],
                params.joint_rollouts,
                params.step_budget,
                &mut rng,
            );
            progress.tick();
            result
        })
        .collect();
    let mut evidence = JointEvidence::default();
    for (&(l, a, b), (counts, ends)) in candidates.iter().zip(joint) {
        evidence.merge(&[a, b], &counts);
        for end in ends {
            transitions.record(l, &[a, b], end);
        }
    }
    library.complex = evidence.complex(0..capabilities.len(), &library.joint_rule)?;
    library.joint = evidence;
    library.transitions = transitions;
    times.joint = clock.elapsed().as_secs_f64();
    Ok(Trained { library, times })
}

/// What [`train_pairs`] learned for some landmarks.
#[derive(Debug, Clone, Default)]
pub struct LandmarkCapabilities {
    /// The feasible capabilities in (landmark, predicate) order, with robustness from rollouts
    /// in the fresh pools' instances.
    pub capabilities: Vec<Capability>,
    /// `ends[i]`: the context identified at the end of each robustness rollout of
    /// `capabilities[i]` (`contexts.len()` when unfamiliar), for the transition model.
    pub ends: Vec<Vec<usize>>,
    /// The infeasible (landmark, predicate) pairs (no starts, or below the feasibility bound).
    pub infeasible: Vec<Infeasible>,
}

/// Learns the capabilities of the landmarks `landmarks` of `contexts`, every predicate of the
/// domain: model-based learning and feasibility from starts of `train_pools`, robustness from
/// starts of `fresh_pools` (both sampled with `contexts`). Pair `(l, p)` draws from the streams
/// of index `l x predicates + p` whichever landmarks are trained together, so full training and
/// lifelong training of a new landmark agree. Stage times are added to `times`.
#[allow(clippy::too_many_arguments)]
pub fn train_pairs<D: Domain>(
    domain: &D,
    params: &TrainParams,
    contexts: &ContextSet,
    landmarks: &[usize],
    train_pools: &StartPools<D::Instance, D::Start>,
    fresh_pools: &StartPools<D::Instance, D::Start>,
    progress: &dyn Progress,
    times: &mut TrainingTimes,
) -> Result<LandmarkCapabilities, TrainError> {
    let learner = params.check()?;
    check_fit(domain, contexts)?;
    let predicates = D::PREDICATE_NAMES.len();
    let index = |l: usize, p: usize| (l * predicates + p) as u64;
    let pairs: Vec<(usize, usize)> = landmarks
        .iter()
        .filter(|&&l| l < contexts.len())
        .flat_map(|&l| (0..predicates).map(move |p| (l, p)))
        .collect();

    let clock = Instant::now();
    progress.stage(Stage::Learning, pairs.len() as u64);
    let learned: Vec<Option<LearnedPair>> = pairs
        .par_iter()
        .map(|&(landmark, predicate)| {
            let pair = Pair {
                domain,
                params,
                learner: &learner,
                contexts,
                pools: train_pools,
                index: index(landmark, predicate),
                landmark,
                predicate,
            };
            let result = pair.learn();
            progress.tick();
            result
        })
        .collect::<Result<_, _>>()?;
    times.learning += clock.elapsed().as_secs_f64();

    let mut out = LandmarkCapabilities::default();
    for (&(landmark, predicate), pair) in pairs.iter().zip(learned) {
        match pair {
            Some(pair) if params.feasibility.is_feasible(&pair.evaluation.learned) => {
                let mut capability =
                    Capability::new(landmark, predicate, pair.policy, Robustness::default());
                capability.evaluation = pair.evaluation;
                capability.training = pair.stats;
                out.capabilities.push(capability);
            }
            pair => out.infeasible.push(Infeasible {
                context: landmark,
                predicate,
                success: pair.map_or_else(Robustness::default, |p| p.evaluation.learned),
            }),
        }
    }

    let clock = Instant::now();
    progress.stage(Stage::Robustness, out.capabilities.len() as u64);
    let robust: Vec<(Robustness, Vec<usize>)> = out
        .capabilities
        .par_iter()
        .map(|c| {
            let index = index(c.context, c.predicate);
            let mut task = RolloutTask::new(
                domain,
                contexts,
                fresh_pools,
                c.context,
                vec![c.predicate],
                task_stream(params.seed, purpose::ROBUSTNESS, index),
            );
            let mut rng = stream(params.seed, index, purpose::ROBUSTNESS);
            let result = run_rollouts(
                &mut task,
                &[&c.policy],
                params.rollouts,
                params.step_budget,
                &mut rng,
            );
            progress.tick();
            result
        })
        .collect();
    for (c, (robustness, ends)) in out.capabilities.iter_mut().zip(robust) {
        c.robustness = robustness;
        out.ends.push(ends);
    }
    times.robustness += clock.elapsed().as_secs_f64();
    Ok(out)
}

struct LearnedPair {
    policy: TabularPolicy,
    stats: crate::policy::TrainingStats,
    evaluation: CapabilityEvaluation,
}

/// One (landmark, predicate) to learn, with everything it draws on.
struct Pair<'a, D: Domain> {
    domain: &'a D,
    params: &'a TrainParams,
    learner: &'a ModelBased,
    contexts: &'a ContextSet,
    pools: &'a StartPools<D::Instance, D::Start>,
    index: u64,
    landmark: usize,
    predicate: usize,
}

impl<D: Domain> Pair<'_, D> {
    fn task(&self, purpose: u64) -> RolloutTask<'_, D> {
        RolloutTask::new(
            self.domain,
            self.contexts,
            self.pools,
            self.landmark,
            vec![self.predicate],
            task_stream(self.params.seed, purpose, self.index),
        )
    }

    /// The learned policy and its feasibility evidence; `None` when the landmark has no start.
    fn learn(&self) -> Result<Option<LearnedPair>, TrainError> {
        if self.pools.pool(self.landmark).is_empty() {
            return Ok(None);
        }
        let err = |source| TrainError::Learn {
            landmark: self.landmark,
            predicate: self.predicate,
            source,
        };
        let (seed, index) = (self.params.seed, self.index);
        let (trials, budget) = (self.params.rollouts, self.params.step_budget);
        let mut task = self.task(purpose::LEARN);
        let mut rng = stream(seed, index, purpose::LEARN);
        let mut counting = VisitCounting::new(&mut task);
        let mut learned = self.learner.learn(&mut counting, &mut rng).map_err(err)?;
        learned.policy = settle_untried(&learned.policy, &counting.visits, |a| {
            self.domain.action_prior(self.predicate, a)
        })
        .map_err(|e| err(e.into()))?;

        // The three policies meet the same starts and noise: fresh tasks from one stream.
        let mut rng = stream(seed, index, purpose::FEASIBILITY);
        let fresh = || self.task(purpose::FEASIBILITY);
        let learned_success =
            evaluate_greedy(&learned.policy, &mut fresh(), trials, budget, &mut rng)
                .map_err(err)?;
        let actions = D::ACTIONS;
        let mut random_rng = stream(seed, index, purpose::RANDOM_POLICY);
        let random_success = evaluate(
            &mut fresh(),
            &mut |_, _| random_rng.random_range(0..actions),
            trials,
            budget,
            &mut rng,
        )
        .map_err(err)?;
        let straight = self.domain.straight_action(self.predicate);
        let straight_success =
            evaluate(&mut fresh(), &mut |_, _| straight, trials, budget, &mut rng).map_err(err)?;
        Ok(Some(LearnedPair {
            policy: learned.policy,
            stats: learned.stats,
            evaluation: CapabilityEvaluation {
                learned: learned_success,
                random: random_success,
                straight: straight_success,
            },
        }))
    }
}
