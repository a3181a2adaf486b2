//! The shadow estimator's inputs (thesis 4.1.1).
