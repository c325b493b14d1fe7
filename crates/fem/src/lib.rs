//! densify-fem (see its issue).
