//! Readers and writers for the formats that users bring.
