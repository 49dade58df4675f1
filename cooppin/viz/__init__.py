"""Viewing: matplotlib figures of run records, and the meshcat scene.

Heavy imports (matplotlib, meshcat) happen inside the submodules, never on
``import cooppin``.
"""
