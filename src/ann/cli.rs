//! Command-line helpers (filled in below).
