"""The connecting rod's physics: its forms (equations and Model named alike), Design and
units (RodUnits), Table 6.1, the speed rule, the slider, stresses, natural frequencies, the MMS."""
