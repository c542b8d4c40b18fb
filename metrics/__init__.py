"""Pure metric functions over arrays: detection, segmentation, tracking, timing. No I/O."""
