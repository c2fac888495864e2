"""Designs: a whole pattern as one small JSON document (noise parameters, colour keys,
seed), made in the viewer and reproduced by ``bake``/``render``/``evaluate --design``."""
