"""The docking navigation unit: an error-state Kalman filter around the strapdown INS, and
the four navigation modes of the paper's Fig. 7 handed over by the distance to the dock."""
