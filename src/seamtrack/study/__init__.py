"""Measurement-system studies: crossed gage R&R, bias and linearity."""
