//! Which calibrators run on a sequence, and which of them fills NN: the one rule the command
//! line, the window and the browser follow.
//!
//! - NN is filled by the user's chosen set where there is one (the first `--calib`, or the one
//!   `--nn` or the window names), else by the bundled set made for the sequence's IMU
//!   ([`bundled_set_for`]), else it stays empty with the reason.
//! - Once the user brought a set, every set that can calibrate the sequence is compared side by
//!   side, NN's among them.

use std::sync::{Arc, OnceLock};

use super::Calibrators;
use crate::error::{Result, Warning};
use crate::provenance::{bundled_set_for, BundledSet};
use crate::Sequence;

/// The name of the bundled networks in a comparison.
pub const BUNDLED: &str = "bundled";

/// A set to run on a sequence for the comparison.
#[derive(Clone)]
pub struct Compared {
    /// Its name: [`BUNDLED`], or the user's.
    pub name: String,
    /// Its calibrators.
    pub set: Arc<Calibrators>,
    /// Whether it also fills NN.
    pub nn: bool,
}

/// A set, or why it is missing.
pub type Loaded = std::result::Result<Arc<Calibrators>, String>;

/// A bundled set, read on first need (a run whose sequences need none pays nothing); clones share it.
#[derive(Clone)]
struct Lazy {
    cell: Arc<OnceLock<Loaded>>,
    load: fn() -> Result<Calibrators>,
}

impl Lazy {
    fn new(load: fn() -> Result<Calibrators>) -> Lazy {
        Lazy { cell: Arc::new(OnceLock::new()), load }
    }
    fn get(&self) -> Loaded {
        self.cell.get_or_init(|| (self.load)().map(Arc::new).map_err(|e| format!("no pretrained calibrators: {e}"))).clone()
    }
}

/// The calibrator sets of a run and which fills NN (see the module's rule).
#[derive(Clone)]
pub struct CalibratorSets {
    /// The bundled sets for EuRoC's ADIS16448 and for the synthetic flights, when in use.
    bundled: Option<[Lazy; 2]>,
    /// Why NN stays empty when nothing serves a sequence and the bundled sets are not in use.
    off: String,
    /// The user's sets, in the order given, by name.
    user: Vec<(String, Arc<Calibrators>)>,
    /// The user's set that fills NN; `None`: the bundled set made for each sequence.
    nn: Option<String>,
    /// Whether the sets are compared once the user brought one.
    compare: bool,
}

impl CalibratorSets {
    /// The bundled sets alone: each sequence gets the one made for its IMU.
    pub fn bundled() -> CalibratorSets {
        CalibratorSets {
            bundled: Some([Lazy::new(Calibrators::pretrained), Lazy::new(Calibrators::pretrained_synthetic)]),
            off: String::new(),
            user: Vec::new(),
            nn: None,
            compare: true,
        }
    }

    /// No calibrator: NN stays empty, saying `why`.
    pub fn none(why: &str) -> CalibratorSets {
        CalibratorSets { bundled: None, off: why.to_string(), user: Vec::new(), nn: None, compare: false }
    }

    /// The user's sets alone, compared, `nn` (else the first) filling NN and running first.
    pub fn given(mut sets: Vec<(String, Calibrators)>, nn: Option<&str>) -> CalibratorSets {
        if let Some(i) = nn.and_then(|want| sets.iter().position(|(n, _)| n == want)) {
            let chosen = sets.remove(i);
            sets.insert(0, chosen);
        }
        let first = sets.first().map(|(n, _)| n.clone());
        let user = sets.into_iter().map(|(n, c)| (n, Arc::new(c))).collect();
        CalibratorSets { bundled: None, off: "no calibrator given".into(), user, nn: first, compare: true }
    }

    /// One set that fills NN for every sequence, not compared (a calibrator under test).
    pub fn nn_only(calibrators: Calibrators) -> CalibratorSets {
        CalibratorSets { compare: false, ..CalibratorSets::given(vec![("NN".into(), calibrators)], None) }
    }

    /// Holds `set` as the user's set `name` (replacing one of that name), which fills NN from now on.
    pub fn add(&mut self, name: &str, set: Arc<Calibrators>) {
        match self.user.iter().position(|(n, _)| n == name) {
            Some(i) => self.user[i].1 = set,
            None => self.user.push((name.to_string(), set)),
        }
        self.nn = Some(name.to_string());
    }

    /// Makes `name` ([`BUNDLED`] or a user's set) fill NN; false if there is none of that name.
    pub fn choose_nn(&mut self, name: &str) -> bool {
        if name == BUNDLED && self.bundled.is_some() {
            self.nn = None;
        } else if self.user.iter().any(|(n, _)| n == name) {
            self.nn = Some(name.to_string());
        } else {
            return false;
        }
        true
    }

    /// Removes the user's set `name` (NN falls back to the bundled set if it filled NN); false if
    /// there is none of that name.
    pub fn remove(&mut self, name: &str) -> bool {
        let before = self.user.len();
        self.user.retain(|(n, _)| n != name);
        if self.nn.as_deref() == Some(name) {
            self.nn = None;
        }
        self.user.len() < before
    }

    /// The user's set that fills NN; `None`: the bundled set made for each sequence.
    pub fn nn_name(&self) -> Option<&str> {
        self.nn.as_deref()
    }

    /// What fills NN, in words (what a calibrated recording's files name).
    pub fn nn_description(&self) -> String {
        self.nn_name().map_or_else(|| "the bundled networks made for this IMU".to_string(), |n| format!("the calibrator set {n}"))
    }

    /// The bundled set for EuRoC's ADIS16448 and for the synthetic flights (each loaded now),
    /// or why it is missing; `None` when the bundled sets are not in use.
    pub fn bundled_sets(&self) -> Option<[(BundledSet, Loaded); 2]> {
        self.bundled.as_ref().map(|[euroc, synthetic]| [(BundledSet::Euroc, euroc.get()), (BundledSet::Synthetic, synthetic.get())])
    }

    /// The bundled set made for `sequence`'s IMU, else why there is none.
    fn bundled_for(&self, sequence: &Sequence) -> Loaded {
        let Some([euroc, synthetic]) = &self.bundled else { return Err(self.off.clone()) };
        match bundled_set_for(sequence)? {
            BundledSet::Euroc => euroc.get(),
            BundledSet::Synthetic => synthetic.get(),
        }
    }

    /// The set that fills NN of `sequence`, or why there is none.
    pub fn serving(&self, sequence: &Sequence) -> Loaded {
        match self.user.iter().find(|(n, _)| Some(n) == self.nn.as_ref()) {
            Some((_, set)) => Ok(set.clone()),
            None => self.bundled_for(sequence),
        }
    }

    /// The sets compared on `sequence`: once the user brought a set, every set that can
    /// calibrate it (the bundled one first), NN's among them; otherwise none.
    pub fn compared(&self, sequence: &Sequence) -> Vec<Compared> {
        if !self.compare || self.user.is_empty() {
            return Vec::new();
        }
        let bundled = self.bundled.as_ref().and_then(|_| self.bundled_for(sequence).ok());
        let bundled = bundled.map(|set| Compared { name: BUNDLED.into(), set, nn: self.nn.is_none() });
        let user =
            self.user.iter().map(|(name, set)| Compared { name: name.clone(), set: set.clone(), nn: self.nn.as_ref() == Some(name) });
        bundled.into_iter().chain(user).collect()
    }

    /// What the calibrators' plausibility checks warned of since last asked, of every set.
    pub fn take_warnings(&self) -> Vec<Warning> {
        let bundled = self.bundled.iter().flatten().filter_map(|l| l.cell.get().and_then(|r| r.as_ref().ok()).cloned());
        bundled.chain(self.user.iter().map(|(_, c)| c.clone())).flat_map(|c| c.take_warnings()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::synthetic::{generate, SyntheticConfig};

    #[test]
    fn nn_is_the_chosen_set_else_the_bundled_one_else_the_reason() {
        let seq = generate(&SyntheticConfig { duration_s: 2.0, ..SyntheticConfig::adis16448(3) });
        let none = CalibratorSets::none("--no-calib");
        assert_eq!(none.serving(&seq).err().as_deref(), Some("--no-calib"));
        assert!(none.compared(&seq).is_empty());

        let mut sets = CalibratorSets::bundled();
        assert!(sets.serving(&seq).is_ok(), "the synthetic flights' bundled set");
        assert!(sets.compared(&seq).is_empty(), "nothing to compare without the user's set");
        let mine = Arc::new(Calibrators::default());
        sets.add("mine", mine.clone());
        assert!(Arc::ptr_eq(&sets.serving(&seq).expect("serves"), &mine));
        let compared: Vec<(String, bool)> = sets.compared(&seq).into_iter().map(|c| (c.name, c.nn)).collect();
        assert_eq!(compared, [(BUNDLED.to_string(), false), ("mine".to_string(), true)]);
        assert!(sets.choose_nn(BUNDLED) && !sets.choose_nn("other"));
        assert!(!Arc::ptr_eq(&sets.serving(&seq).expect("serves"), &mine));
        assert!(sets.remove("mine") && !sets.remove("mine"));
        assert!(sets.compared(&seq).is_empty());

        let given = CalibratorSets::given(vec![("a".into(), Calibrators::default()), ("b".into(), Calibrators::default())], Some("b"));
        let compared: Vec<(String, bool)> = given.compared(&seq).into_iter().map(|c| (c.name, c.nn)).collect();
        assert_eq!(compared, [("b".to_string(), true), ("a".to_string(), false)], "--nn's set runs first");
        assert!(CalibratorSets::nn_only(Calibrators::default()).compared(&seq).is_empty());
    }
}
