//! densify-law (see its issue).
