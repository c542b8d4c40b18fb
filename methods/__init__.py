"""Segmenters, descriptors, classifiers, trackers and the named pipelines that compose them."""
