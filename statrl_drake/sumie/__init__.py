"""The sumi-e artist agent of book §7.4: a brush learning strokes with REINFORCE.

- :mod:`.shapes`: stroke shapes, their boundary, medial axis and curvature (OpenCV);
  the 80-shape training library and new shapes;
- :mod:`.brush`: the brush agent's footprint, state features, actions and reward, batched;
- :mod:`.env`: the training queue as a REINFORCE environment, and drawing a shape;
- :mod:`.render`: ink rendering of footprints on an OpenCV canvas;
- :mod:`.dp`: the dynamic-programming baseline (Xie et al. 2011);
- :mod:`.system`: the brush as a discrete-time Drake LeafSystem;
- :mod:`.photo`: converting a photograph into sumi-e strokes.
"""
