"""One module per command: the library job and the Result it returns (save/load); the whole
set for notebooks is ``biotac_calib.api``."""
