//! Methods = an actor-mean architecture × a loss regulariser, with their hyperparameters.
//!
//! Any architecture combines with any regulariser (`lipsnet+l2c2`, `local_sn+caps`, ...);
//! the paper's eight methods are named presets. Hyperparameters default to the paper's table
//! (seed paper, "Hyperparameters used during training for every method") for the task's
//! family: its Gymnasium column, or one of its four robotics columns.

use crate::Activation;
use crate::caps::CapsConfig;
use crate::l2c2::L2C2Config;
use crate::lipsnet::LipsNetConfig;
use crate::liu_lipschitz::LiuLipschitzConfig;
use crate::local_sn::LocalSnConfig;
use crate::regularizer::LossTerms;
use serde::{Deserialize, Serialize};
use std::sync::RwLock;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Architecture {
    Mlp,
    LocalSn,
    LiuLipschitz,
    Lipsnet,
}

/// A regulariser of PPO's loss, or none: a handle on the registry below, equal by name.
#[derive(Clone, Copy)]
pub struct Regularizer {
    name: &'static str,
    source: Source,
}

#[derive(Clone, Copy)]
enum Source {
    None,
    /// A shipped one: its settings, which are its hyperparameters' table in `MethodParams`.
    BuiltIn(fn(&MethodParams) -> &dyn LossTerms),
    /// One registered at run time, with its settings in its own value.
    Registered(&'static dyn LossTerms),
}

/// The regularisers that ship, in the order `workbench methods` lists them: a new one is its
/// file, its table in [`MethodParams`], and a line here.
pub const BUILT_IN: &[Regularizer] = &[Regularizer::CAPS, Regularizer::L2C2];

static REGISTERED: RwLock<Vec<&'static dyn LossTerms>> = RwLock::new(Vec::new());

impl PartialEq for Regularizer {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl Eq for Regularizer {}

impl std::fmt::Debug for Regularizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl Architecture {
    pub const ALL: [Architecture; 4] = [Self::Mlp, Self::LocalSn, Self::LiuLipschitz, Self::Lipsnet];

    /// The registry of architectures: this one as an actor mean of `in_dim → out_dim`, its
    /// parameters registered under `name`. The plain MLP's output layer starts at gain 0.01
    /// (SB3's policy head).
    pub fn build(
        self,
        ps: &mut crate::ParamStore,
        name: &str,
        (in_dim, out_dim): (usize, usize),
        params: &MethodParams,
        rng: &mut crate::Rng,
    ) -> candle_core::Result<crate::ActorMean> {
        use crate::ActorMean;
        Ok(match self {
            Self::Mlp => {
                let c = &params.mlp;
                ActorMean::of(crate::Mlp::new(ps, name, (in_dim, &c.hidden, out_dim), c.activation, 0.01, rng)?)
            }
            Self::LocalSn => {
                ActorMean::of(crate::local_sn::LocalSn::new(ps, name, in_dim, out_dim, &params.local_sn, rng)?)
            }
            Self::LiuLipschitz => ActorMean::of(crate::liu_lipschitz::LiuLipschitz::new(
                ps,
                name,
                in_dim,
                out_dim,
                &params.liu_lipschitz,
                rng,
            )?),
            Self::Lipsnet => {
                ActorMean::of(crate::lipsnet::LipsNet::new(ps, name, in_dim, out_dim, &params.lipsnet, rng)?)
            }
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Mlp => "mlp",
            Self::LocalSn => "local_sn",
            Self::LiuLipschitz => "liu_lipschitz",
            Self::Lipsnet => "lipsnet",
        }
    }
}

impl Regularizer {
    pub const NONE: Self = Self { name: "none", source: Source::None };
    pub const CAPS: Self = Self { name: "caps", source: Source::BuiltIn(|p| &p.caps) };
    pub const L2C2: Self = Self { name: "l2c2", source: Source::BuiltIn(|p| &p.l2c2) };

    /// None, then the regularisers that ship.
    pub fn built_in() -> Vec<Self> {
        std::iter::once(Self::NONE).chain(BUILT_IN.iter().copied()).collect()
    }

    /// [`Regularizer::built_in`] and those registered at run time.
    pub fn all() -> Vec<Self> {
        let registered = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
        let mut all = Self::built_in();
        all.extend(registered.iter().map(|&t| Self { name: t.name(), source: Source::Registered(t) }));
        all
    }

    /// The regulariser of this name (`none` included).
    pub fn named(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|r| r.name == name)
    }

    /// Add a regulariser at run time; from then on it is a method by its name, as a shipped one.
    /// A name that is taken (`none` and the shipped ones included) is refused.
    pub fn register(terms: &'static dyn LossTerms) -> Result<(), String> {
        let name = terms.name();
        if Self::named(name).is_some() {
            return Err(format!("a regulariser named '{name}' exists already"));
        }
        REGISTERED.write().unwrap_or_else(|e| e.into_inner()).push(terms);
        Ok(())
    }

    /// The loss terms this one adds to PPO's with `params` (none for `NONE`).
    pub fn loss_terms(self, params: &MethodParams) -> Option<&dyn LossTerms> {
        match self.source {
            Source::None => None,
            Source::BuiltIn(settings) => Some(settings(params)),
            Source::Registered(terms) => Some(terms),
        }
    }

    /// Errors in the settings this one uses, and warnings for settings that make it a no-op;
    /// a shipped one's name its table in `params`.
    pub fn check(self, params: &MethodParams) -> Result<Vec<String>, String> {
        let Some(terms) = self.loss_terms(params) else { return Ok(Vec::new()) };
        let table = |m: String| match self.source {
            Source::BuiltIn(_) => format!("params.{}: {m}", self.name),
            _ => m,
        };
        Ok(terms.check().map_err(table)?.into_iter().map(table).collect())
    }

    pub fn name(self) -> &'static str {
        self.name
    }
}

/// The paper's eight methods: (preset name, architecture, regulariser).
pub const PRESETS: &[(&str, Architecture, Regularizer)] = &[
    ("vanilla", Architecture::Mlp, Regularizer::NONE),
    ("caps", Architecture::Mlp, Regularizer::CAPS),
    ("l2c2", Architecture::Mlp, Regularizer::L2C2),
    ("local_sn", Architecture::LocalSn, Regularizer::NONE),
    ("liu_lipschitz", Architecture::LiuLipschitz, Regularizer::NONE),
    ("lipsnet", Architecture::Lipsnet, Regularizer::NONE),
    ("lipsnet_caps", Architecture::Lipsnet, Regularizer::CAPS),
    ("lipsnet_l2c2", Architecture::Lipsnet, Regularizer::L2C2),
];

/// A method name ending in this (`vanilla_no_dr`) is that method trained without the task's
/// domain randomisation: the paper's ablation. The network and loss are the method's; the
/// training configuration turns the task's DR off.
pub const NO_DR_SUFFIX: &str = "_no_dr";

/// Whether the method name asks for training without domain randomisation.
pub fn without_dr(name: &str) -> bool {
    name.trim().ends_with(NO_DR_SUFFIX)
}

/// A method name: a preset (`lipsnet_caps`), `architecture+regulariser` (`local_sn+caps`), or
/// either part alone (`liu_lipschitz` = with no regulariser, `caps` = on the plain MLP).
pub fn parse(name: &str) -> Result<(Architecture, Regularizer), String> {
    let name = name.trim();
    let name = name.strip_suffix(NO_DR_SUFFIX).unwrap_or(name);
    if let Some((_, a, r)) = PRESETS.iter().find(|(n, _, _)| *n == name) {
        return Ok((*a, *r));
    }
    let arch = |s: &str| Architecture::ALL.into_iter().find(|a| a.name() == s);
    let reg = Regularizer::named;
    let unknown = || {
        let presets: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
        let archs: Vec<&str> = Architecture::ALL.iter().map(|a| a.name()).collect();
        let regs: Vec<&str> = Regularizer::all().into_iter().map(Regularizer::name).collect();
        format!(
            "unknown method '{name}'; use a preset ({}) or ARCHITECTURE+REGULARIZER with architecture one of {} and regularizer one of {}",
            presets.join(", "),
            archs.join(", "),
            regs.join(", ")
        )
    };
    match name.split_once('+') {
        Some((a, r)) => Ok((arch(a.trim()).ok_or_else(unknown)?, reg(r.trim()).ok_or_else(unknown)?)),
        None => arch(name).map(|a| (a, Regularizer::NONE)).ok_or_else(unknown),
    }
}

/// Which column of the paper's hyperparameter table a task takes its defaults from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    Gymnasium,
    ShadowHand,
    MotionImitation,
    Velocity,
    Handstand,
}

impl Family {
    pub const ALL: [Family; 5] =
        [Self::Gymnasium, Self::ShadowHand, Self::MotionImitation, Self::Velocity, Self::Handstand];

    /// Its name in the task registry, configs and `--family`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Gymnasium => "gymnasium",
            Self::ShadowHand => "shadow_hand",
            Self::MotionImitation => "motion_imitation",
            Self::Velocity => "velocity",
            Self::Handstand => "handstand",
        }
    }

    /// The family of this name, or an error that lists them.
    pub fn named(name: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|f| f.name() == name).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|f| f.name()).collect();
            format!("unknown family '{name}'; use one of {}", names.join(", "))
        })
    }
}

/// The actor's plain MLP (vanilla, and the base of CAPS and L2C2).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MlpConfig {
    /// SB3 MlpPolicy `net_arch` pi=[64, 64].
    pub hidden: Vec<usize>,
    /// SB3 `activation_fn=nn.Tanh`.
    pub activation: Activation,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self { hidden: vec![64, 64], activation: Activation::Tanh }
    }
}

/// Hyperparameters of every architecture and regulariser; only the chosen ones are used.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MethodParams {
    pub mlp: MlpConfig,
    pub local_sn: LocalSnConfig,
    pub liu_lipschitz: LiuLipschitzConfig,
    pub lipsnet: LipsNetConfig,
    pub caps: CapsConfig,
    pub l2c2: L2C2Config,
}

impl MethodParams {
    /// The paper's table for `family`.
    ///
    /// L2C2 in the Gymnasium column: the paper prints λ_lower = 0.0, which makes ε = 0 and turns
    /// L2C2 off under every public formula (docs/methods.md §3.5). The paper's Gymnasium L2C2 results
    /// are all within 1 sd of Vanilla (e.g. Pendulum −962±44 vs −944±57, Sm 0.73±0.08 vs
    /// 0.77±0.04), so they cannot tell the literal 0 (L2C2 off) from 0.01. The preset uses 0.01
    /// — the paper's own value for every other column and the reference port's — so that "l2c2"
    /// is L2C2. The literal table is `L2C2Config::paper_gymnasium()`; setting
    /// `params.l2c2.lambda_lower = 0.0` reproduces it, with a warning.
    pub fn paper(family: Family) -> Self {
        let mut p = Self::default();
        if family == Family::Gymnasium {
            return p;
        }
        // rsl_rl / legged_gym ActorCritic: actor_hidden_dims [512, 256, 128], activation "elu".
        p.mlp = MlpConfig { hidden: vec![512, 256, 128], activation: Activation::Elu };
        // Local SN and Liu-Lipschitz replace that MLP, so they take its shape (their Gymnasium
        // [64, 64] tanh would make them ~30x smaller than the vanilla actor). ELU (α = 1) is
        // 1-Lipschitz, as both bounds assume of the activation.
        p.local_sn.hidden = p.mlp.hidden.clone();
        p.local_sn.activation = Activation::Elu;
        p.liu_lipschitz.hidden = p.mlp.hidden.clone();
        p.liu_lipschitz.activation = Activation::Elu;
        p.caps = CapsConfig::robotics();
        p.l2c2 = L2C2Config::robotics();
        p.lipsnet.lambda = match family {
            Family::ShadowHand => 1e-5,
            Family::Handstand => 1e-4,
            _ => 1e-3,
        };
        p.lipsnet.f_hidden = if family == Family::Handstand { vec![512, 256, 128] } else { vec![512, 256] };
        p.liu_lipschitz.lambda = match family {
            Family::ShadowHand => 1e-7,
            Family::Velocity => 1e-5,
            _ => 1e-6,
        };
        p.liu_lipschitz.initial_lipschitz = if family == Family::Velocity { 1.0 } else { 10.0 };
        p
    }

    /// Configuration problems of the parts `arch` and `reg` use (errors), and warnings for a
    /// configuration that silently does nothing.
    pub fn check(&self, arch: Architecture, reg: Regularizer) -> Result<Vec<String>, String> {
        let mut warnings = Vec::new();
        warnings.extend(reg.check(self)?);
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() { Ok(()) } else { Err(format!("{name} must be positive")) }
        };
        match arch {
            Architecture::Mlp => {}
            Architecture::LocalSn => {
                positive("params.local_sn.delta", self.local_sn.delta)?;
                positive("params.local_sn.output_gain", self.local_sn.output_gain)?;
            }
            Architecture::LiuLipschitz => {
                positive("params.liu_lipschitz.initial_lipschitz", self.liu_lipschitz.initial_lipschitz)?;
                if self.liu_lipschitz.lambda == 0.0 {
                    warnings.push("params.liu_lipschitz.lambda = 0: the Lipschitz bound is not pushed down".into());
                }
            }
            Architecture::Lipsnet => {
                positive("params.lipsnet.eps", self.lipsnet.eps)?;
                if self.lipsnet.lambda == 0.0 {
                    warnings.push("params.lipsnet.lambda = 0: K(x) is not regularised".into());
                }
            }
        }
        Ok(warnings)
    }
}

/// A resolved method: what to build and with which hyperparameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Method {
    pub architecture: Architecture,
    pub regularizer: Regularizer,
    pub params: MethodParams,
}

impl Method {
    /// Parse `name` (see [`parse`]) and check the hyperparameters it uses; returns the method
    /// and any warnings (a regulariser configured into a no-op, ...).
    pub fn new(name: &str, params: MethodParams) -> Result<(Self, Vec<String>), String> {
        let (architecture, regularizer) = parse(name)?;
        let warnings = params.check(architecture, regularizer)?;
        Ok((Self { architecture, regularizer, params }, warnings))
    }

    /// Vanilla PPO with the Gymnasium defaults.
    pub fn vanilla() -> Self {
        Self { architecture: Architecture::Mlp, regularizer: Regularizer::NONE, params: MethodParams::default() }
    }

    /// `architecture+regularizer`.
    pub fn label(&self) -> String {
        format!("{}+{}", self.architecture.name(), self.regularizer.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_and_combinations_parse_and_typos_are_explained() {
        assert_eq!(parse("lipsnet_l2c2"), Ok((Architecture::Lipsnet, Regularizer::L2C2)));
        assert_eq!(parse("local_sn+caps"), Ok((Architecture::LocalSn, Regularizer::CAPS)));
        assert_eq!(parse("lipsnet+l2c2"), parse("lipsnet_l2c2"));
        assert_eq!(parse("mlp+none"), parse("vanilla"));
        assert_eq!(parse("liu_lipschitz"), Ok((Architecture::LiuLipschitz, Regularizer::NONE)));
        assert_eq!(parse("vanilla_no_dr"), parse("vanilla"));
        assert_eq!(parse("lipsnet+l2c2_no_dr"), parse("lipsnet_l2c2"));
        assert!(without_dr("vanilla_no_dr") && !without_dr("vanilla"));
        let e = parse("lipsnet+cap").unwrap_err();
        assert!(e.contains("unknown method 'lipsnet+cap'") && e.contains("l2c2"), "{e}");
        assert!(parse("vanila").is_err());
        // every architecture × regulariser is reachable
        for a in Architecture::ALL {
            for r in Regularizer::built_in() {
                assert_eq!(parse(&format!("{}+{}", a.name(), r.name())), Ok((a, r)));
            }
        }
    }

    #[test]
    fn paper_columns_carry_the_table_and_the_l2c2_choice_is_explicit() {
        let g = MethodParams::paper(Family::Gymnasium);
        assert_eq!((g.caps.sigma, g.caps.lambda_t, g.caps.lambda_s), (0.1, 0.1, 0.5));
        assert_eq!((g.lipsnet.lambda, g.lipsnet.f_hidden.clone()), (0.1, vec![64, 64]));
        assert_eq!(g.l2c2.lambda_lower, 0.01, "Gymnasium preset deliberately departs from the printed 0.0");
        assert!(g.check(Architecture::Mlp, Regularizer::L2C2).unwrap().is_empty());
        let literal = MethodParams { l2c2: L2C2Config::paper_gymnasium(), ..g.clone() };
        assert_eq!(literal.check(Architecture::Mlp, Regularizer::L2C2).unwrap().len(), 1, "the no-op warns");
        let h = MethodParams::paper(Family::Handstand);
        assert_eq!((h.lipsnet.lambda, h.lipsnet.f_hidden.clone()), (1e-4, vec![512, 256, 128]));
        assert_eq!(MethodParams::paper(Family::Velocity).liu_lipschitz.initial_lipschitz, 1.0);
        assert_eq!(MethodParams::paper(Family::ShadowHand).liu_lipschitz.lambda, 1e-7);
        assert_eq!(MethodParams::paper(Family::ShadowHand).caps.lambda_t, 0.01);
        let v = MethodParams::paper(Family::Velocity);
        assert_eq!((v.mlp.hidden.clone(), v.mlp.activation), (vec![512, 256, 128], Activation::Elu));
        assert_eq!(g.mlp, MlpConfig::default(), "Gymnasium keeps SB3's [64, 64] tanh");
        assert_eq!((v.local_sn.hidden.clone(), v.liu_lipschitz.activation), (vec![512, 256, 128], Activation::Elu));
    }
}
