"""Systems shipped with overact_pin beyond arms: URDF generators and their closed forms.

- :mod:`overact_pin.systems.cmg`: the four-CMG pyramid cluster (Wie 2008, §7.3).
"""
