# Column map of survey.fits (made by `bayeswl make-survey-example`): shapes carry
# per-galaxy responses R11/R22, an additive bias C1/C2 and m = -0.015 (docs/survey.md)
columns:
  ra: RA
  dec: DEC
  e1: E_1
  e2: E_2
  weight: WEIGHT
  z: Z_PHOT
  R11: R11
  R22: R22
  c1: C1
  c2: C2
  m: -0.015
centre:
  ra: 150.1
  dec: 2.2
field_size: 200 arcsec
