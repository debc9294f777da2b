"""Tunnels: the pipe-in-pipe model of a lined circular tunnel and the track on its invert.

- :mod:`~solver.tunnel.shell`: the lining as a Flügge thin shell;
- :mod:`~solver.tunnel.cavity`: the soil as a full space with a cylindrical cavity;
- :mod:`~solver.tunnel.pip`: the two coupled per ring mode and axial wavenumber;
- :mod:`~solver.tunnel.wavenumber`: the axial wavenumber rule and inverse transform;
- :mod:`~solver.tunnel.model`: the tunnel's invert and wall kernels per frequency;
- :mod:`~solver.tunnel.halfspace_correction`: the PiP field through the free surface and
  the layers above the tunnel (ground-surface receivers, and soil receivers at depth with
  the PiP field at the point, :meth:`~solver.tunnel.model.TunnelModel.point_kernel`);
- :mod:`~solver.tunnel.track`: the slab_beam track on the invert (the chain's track model);
- :mod:`~solver.tunnel.build`, :mod:`~solver.tunnel.series`: scenario in, series out;
- :mod:`~solver.tunnel.convergence`: the ring-mode count checked against one refinement
  step at the scenario's outputs, raised until it holds them within 0.5 dB;
- :mod:`~solver.tunnel.critical_speed`: the coupled track/tunnel/soil dispersion's least
  phase speed (``summary.critical_speed_m_s``) and the speed warnings;
- :mod:`~solver.tunnel.study`: the metro study's vehicle variants on one tunnel track;
- :mod:`~solver.tunnel.fullspace`: Stokes' full-space Green's function (reference).
"""
