//! The discretised rod: the immutable part of a simulation (the cable, how it
//! is gripped, and the numerical stiffnesses derived from them).

use nalgebra::Vector3;

use crate::dlo::{CableEnd, Dlo, DloError, Grip, GRAVITY};

pub use crate::scene::GRIPPER_RADIUS;

/// Invalid simulator input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A cable or grip parameter is out of range.
    #[error(transparent)]
    Dlo(#[from] DloError),
    /// A pose, force or option is not finite or out of range.
    #[error("simulator input `{field}`: {expected}")]
    Input {
        /// The offending argument.
        field: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// The state was made for another discretisation.
    #[error("rod state has {found} nodes but the model has {expected}")]
    StateMismatch {
        /// Nodes in the model.
        expected: usize,
        /// Nodes in the state.
        found: usize,
    },
}

/// The discretised cable: a [`Dlo`] and its [`Grip`], split into segments so
/// that one node lies exactly at the grip point, with the numerical
/// stiffnesses of the inextensibility and contact penalties. Immutable during a
/// simulation (MuJoCo's mjModel); everything that changes is in
/// [`RodState`](super::RodState).
#[derive(Clone, Debug, PartialEq)]
pub struct RodModel {
    /// The cable.
    pub dlo: Dlo,
    /// Where and from which end it is gripped.
    pub grip: Grip,
    /// Rest length of each segment i (between nodes i and i + 1), m. Uniform
    /// on each side of the grip node; the two sides may differ.
    pub rest_lengths: Vec<f64>,
    /// Lumped mass of each node (half of each adjacent segment), kg.
    pub node_masses: Vec<f64>,
    /// Arc length of each node from node 0, m.
    pub node_arc: Vec<f64>,
    /// Index of the node held at the grip point.
    pub grip_node: usize,
    /// +1 when the gripper's +x axis points toward increasing node index (the
    /// manipulated end is V_E), -1 when it points toward node 0.
    pub index_sign: f64,
    /// Axial stiffness EA of the inextensibility penalty, N. Chosen so that
    /// the expected tension stretches a segment by about 1e-5.
    pub axial_stiffness: f64,
    /// Initial normal (and tangential) stiffness of a contact, N/m; raised per
    /// contact when a contact penetrates more than 1 % of the radius.
    pub contact_stiffness: f64,
    /// The load scale the convergence tolerance refers to: the cable's
    /// weight plus the magnitude of any applied end force, or the floor set
    /// by [`RodModel::with_force_scale`] if larger, N.
    pub force_scale: f64,
    /// The floor of `force_scale`, N (0 unless set).
    min_force_scale: f64,
    /// An optional constant force applied at a cable end (node 0 or n), N,
    /// world frame: the tip load of the validation cases.
    pub end_force: Option<(CableEnd, Vector3<f64>)>,
}

impl RodModel {
    /// Discretises `dlo` gripped as `grip`. A grip within a tenth of a
    /// segment of an end is moved onto the end node (a shorter end segment
    /// would spoil the conditioning for nothing).
    pub fn new(dlo: &Dlo, grip: Grip) -> Result<Self, SimError> {
        dlo.validate()?;
        grip.validate(dlo.length)?;
        let n = dlo.segments;
        let length = dlo.length;
        let h = length / n as f64;
        // Arc length of the grip point from node 0.
        let mut s_grip = match grip.end {
            CableEnd::Start => grip.distance,
            CableEnd::End => length - grip.distance,
        };
        if s_grip < 0.1 * h {
            s_grip = 0.0;
        } else if length - s_grip < 0.1 * h {
            s_grip = length;
        }
        let mut n_a = (n as f64 * s_grip / length).round() as usize;
        if s_grip > 0.0 {
            n_a = n_a.max(1);
        }
        if s_grip < length {
            n_a = n_a.min(n - 1);
        }
        let mut rest_lengths = Vec::with_capacity(n);
        for i in 0..n {
            rest_lengths.push(if i < n_a {
                s_grip / n_a as f64
            } else {
                (length - s_grip) / (n - n_a) as f64
            });
        }
        let mut node_masses = vec![0.0; n + 1];
        for (i, l) in rest_lengths.iter().enumerate() {
            let half = 0.5 * dlo.mass_per_length * l;
            node_masses[i] += half;
            node_masses[i + 1] += half;
        }
        let mut node_arc = Vec::with_capacity(n + 1);
        let mut s = 0.0;
        node_arc.push(0.0);
        for l in &rest_lengths {
            s += l;
            node_arc.push(s);
        }
        let index_sign = match grip.end {
            CableEnd::End => 1.0,
            CableEnd::Start => -1.0,
        };
        let mut model = RodModel {
            dlo: dlo.clone(),
            grip,
            rest_lengths,
            node_masses,
            node_arc,
            grip_node: n_a,
            index_sign,
            axial_stiffness: 0.0,
            contact_stiffness: 0.0,
            force_scale: 0.0,
            min_force_scale: 0.0,
            end_force: None,
        };
        model.update_scales();
        Ok(model)
    }

    /// The same model with a constant force (N, world frame) on the node at
    /// `end`: the tip load of a cantilever test.
    pub fn with_end_force(mut self, end: CableEnd, force: Vector3<f64>) -> Result<Self, SimError> {
        if !force.iter().all(|v| v.is_finite()) {
            return Err(SimError::Input { field: "tip_load", expected: "a finite force (N)" });
        }
        self.end_force = Some((end, force));
        self.update_scales();
        Ok(self)
    }

    /// The same model with its load scale (and so the convergence tolerance
    /// and the penalty stiffnesses) raised to at least `force` (N): a
    /// stretch cut from a longer cable keeps the whole cable's scales, so
    /// that its contacts are as stiff and its solves as hard as in the whole.
    pub fn with_force_scale(mut self, force: f64) -> Result<Self, SimError> {
        if !(force.is_finite() && force > 0.0) {
            return Err(SimError::Input { field: "force_scale", expected: "finite and > 0 (N)" });
        }
        self.min_force_scale = force;
        self.update_scales();
        Ok(self)
    }

    fn update_scales(&mut self) {
        let dlo = &self.dlo;
        let weight = dlo.mass_per_length * dlo.length * GRAVITY;
        let end = self.end_force.map_or(0.0, |(_, f)| f.norm());
        self.force_scale = (weight + end).max(self.min_force_scale);
        // The tension a segment must carry: the loads, or the force that bends
        // the cable noticeably over its length, whichever is larger.
        let tension = self.force_scale.max(dlo.bending_stiffness / (dlo.length * dlo.length));
        self.axial_stiffness = 1e5 * tension;
        // About 0.2 % of the radius of penetration under the whole weight.
        self.contact_stiffness = self.force_scale / (0.002 * dlo.radius);
    }

    /// Number of segments n.
    pub fn segments(&self) -> usize {
        self.rest_lengths.len()
    }

    /// Number of nodes n + 1.
    pub fn nodes(&self) -> usize {
        self.rest_lengths.len() + 1
    }

    /// Node index of a cable end.
    pub fn end_node(&self, end: CableEnd) -> usize {
        match end {
            CableEnd::Start => 0,
            CableEnd::End => self.segments(),
        }
    }

    /// Arc length of node i from node 0, m.
    pub fn arc_length(&self, node: usize) -> f64 {
        self.node_arc[node]
    }
}
