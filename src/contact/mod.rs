//! The paper's contact formalism (§2, Fig. 2): contact states, stability
//! classes, contact situations and transition classes.

pub mod stability;
pub mod state;
pub mod transition;

pub use stability::{critical_free_angle_deg, edge_stability, StabilityParams};
pub use state::{
    face_numbers, CablePrimitive, ContactSituation, ContactState, Dimension, EnvPrimitive, NotationError,
    Stability,
};
pub use transition::TransitionClass;
