# The simulated truth of survey.fits (seed 2026, realisation 0); x west, y north [arcsec] about the centre
main:
  ra: 150.1
  dec: 2.2
  m200: 800000000000000.0
  x: 0.0
  y: 0.0
sub1:
  ra: 150.1
  dec: 2.2136111111111116
  m200: 80000000000000.0
  x: 0.0
  y: 49.0
