"""DAIDALUS-compatible Detect-And-Avoid in the horizontal plane (see ../shared/daa-spec.md)."""
