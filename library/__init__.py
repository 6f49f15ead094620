"""The acausal component library: translational, rotational, thermal, signals, conversion,
examples."""
