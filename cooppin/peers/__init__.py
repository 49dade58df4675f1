"""Peer simulators: the same closed chain and controller run by another engine, for ``cooppin bench --peer``.

- :mod:`cooppin.peers.mujoco`: MuJoCo with weld equality constraints (the optional
  ``[bench]`` extra, ``pip install "cooppin[bench]"``).
"""
