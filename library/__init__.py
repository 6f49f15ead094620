"""The acausal component library: translational, rotational, signals, conversion, examples."""
