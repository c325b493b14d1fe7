//! densify-fit (see its issue).
