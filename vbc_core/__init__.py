"""vbc: vision-based, network-free robot communication.

The language (``vbc_core.grammar``) is pure; modalities, simulators, actuators and frame
sources are plugins (``vbc_core.hookspecs``), the built-in ones in ``plugins/``.
"""

__version__ = "0.1.0"
