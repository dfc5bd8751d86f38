"""The biotac-calib command line (installed as ``biotac_calib_cli``)."""
