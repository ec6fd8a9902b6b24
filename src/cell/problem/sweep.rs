//! A family's continuation coordinate and the groups at each of its values.

use super::Companion;
use crate::model::{ParamName, Params};
use crate::model::{SiAxis, SiParams, Swept};

/// How a family's continuation coordinate maps to the seven groups: one swept group,
/// optionally in its logarithm, optionally with a companion moving in proportion.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// All groups but the swept one (and its companion).
    pub base: Params,
    /// The swept group.
    pub param: ParamName,
    /// Continue in ln(value).
    pub log: bool,
    /// A group moving in proportion.
    pub companion: Option<Companion>,
    /// Where an SI input is swept instead (`param` is then the first group it enters):
    /// the groups follow from the SI inputs at each value, and a linear coordinate is the
    /// value in units of [`SiAxis::unit_value`].
    pub si: Option<SiAxis>,
    /// Values given by the user (from, to, marks): in log coordinates exp(ln v) need not
    /// round back to v, so these coordinates map back to their values exactly.
    pinned: Vec<(f64, f64)>,
}

impl Sweep {
    /// `param` swept from `base`, linearly or in its logarithm.
    pub fn new(base: Params, param: ParamName, log: bool) -> Self {
        Sweep {
            base,
            param,
            log,
            companion: None,
            si: None,
            pinned: Vec::new(),
        }
    }

    /// An SI input swept from `axis.base`, linearly or in its logarithm; `groups` are the
    /// groups at the base.
    pub fn si(axis: SiAxis, log: bool) -> Self {
        let param = axis.name.groups()[0];
        Sweep {
            si: Some(axis),
            ..Sweep::new(axis.base.groups(), param, log)
        }
    }

    /// The size of one unit of the swept value: 1 for a group, the SI input's
    /// [`SiAxis::unit_value`] for an SI sweep.
    pub fn unit_value(&self) -> f64 {
        self.si.as_ref().map_or(1.0, |a| a.unit_value())
    }

    /// What is swept.
    pub fn swept(&self) -> Swept {
        match &self.si {
            Some(axis) => Swept::Si(axis.name),
            None => Swept::Group(self.param),
        }
    }

    /// The SI inputs at coordinate `p`, for an SI sweep.
    pub fn si_at(&self, p: f64) -> Option<SiParams> {
        self.si.as_ref().map(|axis| axis.inputs_at(self.value(p)))
    }

    /// Make `value`'s coordinate map back to exactly `value`.
    pub fn pin(&mut self, value: f64) {
        self.pinned.push((self.coordinate(value), value));
    }

    /// Parameter value at continuation coordinate `p`.
    pub fn value(&self, p: f64) -> f64 {
        if let Some(&(_, v)) = self.pinned.iter().find(|(c, _)| *c == p) {
            return v;
        }
        match (&self.si, self.log) {
            (_, true) => p.exp(),
            (Some(axis), false) => p * axis.unit_value(),
            (None, false) => p,
        }
    }

    /// Continuation coordinate of a parameter value.
    pub fn coordinate(&self, value: f64) -> f64 {
        match (&self.si, self.log) {
            (_, true) => value.ln(),
            (Some(axis), false) => value / axis.unit_value(),
            (None, false) => value,
        }
    }

    /// The seven groups at coordinate `p`.
    pub fn params_at(&self, p: f64) -> Params {
        let v = self.value(p);
        if let Some(axis) = &self.si {
            return axis.groups_at(v);
        }
        let mut params = self.base.with(self.param, v);
        if let Some(c) = self.companion {
            params.set(c.param, c.ratio * v);
        }
        params
    }
}
