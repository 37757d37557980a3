//! One procedural generator per category (owned by the object-library work).
