//! densify-dem (see its issue).
