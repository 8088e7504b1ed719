"""blade_tunnel: what ties the rig, the test programme and the analyzer together.

The top floor of the house (``blade_tunnel → {blade_analysis, blade_excitation} → blade_sim``,
enforced by the import-linter contracts in pyproject.toml): the ``blade-tunnel`` command line
and every subcommand (:mod:`~blade_tunnel.cli`), the campaign file and runner
(:mod:`~blade_tunnel.campaign`, :mod:`~blade_tunnel.ros.campaign`), the run report
(:mod:`~blade_tunnel.report`), ``bag`` commands and the rerun of a bag
(:mod:`~blade_tunnel.bag_cli`, :mod:`~blade_tunnel.rerun`), the theory analyses' command
(:mod:`~blade_tunnel.analyze_cli`), nonlinear sweeps (:mod:`~blade_tunnel.sweeps`), maps on Dask
(:mod:`~blade_tunnel.maps`) and model updating (:mod:`~blade_tunnel.calibrate`).
"""
