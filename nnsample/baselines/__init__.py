"""Peer planners measured behind the same planning contract and closed loop as the NN sampler.

Each baseline is an optional extra (its dependencies are not installed by default) and is imported
lazily: ``from nnsample.baselines import mppi``.
"""
