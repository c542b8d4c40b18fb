"""Procedural scenes, sensor models and ray casting, sequences and presets for skyscan datasets."""
