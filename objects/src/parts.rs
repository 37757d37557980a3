//! Shared part builders (owned by the object-library work).
