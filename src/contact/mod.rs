//! The paper's contact formalism (§2, Fig. 2): contact states, stability
//! classes, contact situations and transition classes.

pub mod classify;
pub mod probe;
pub mod stability;
pub mod state;
pub mod transition;

pub use classify::{classify, classify_with, feature_stability, locate, Tolerances};
pub use probe::{probe_stability, Arrival, ProbeHold, ProbeReport, ProbeSettings, MIN_FREE_SEGMENTS};
pub use stability::{critical_free_angle_deg, edge_stability, StabilityParams};
pub use state::{
    essential, face_numbers, guiding, same_contact, CablePrimitive, ContactSituation, ContactState,
    Dimension, EnvPrimitive, NotationError, Stability,
};
pub use transition::TransitionClass;
