"""Physical constants used on all three sides, SI units, each with its source.

Only values that are properties of nature or of a named standard live here. Anything a
scenario may choose (gravity model degree, space weather, spacecraft properties) lives
in the scenario YAML, not in code.
"""

#: Earth gravitational parameter (m^3/s^2), EGM96 / the paper's STK setting.
MU_EARTH_M3_S2 = 3.986004415e14
#: Earth equatorial radius (m) that goes with EGM96 (and with the J2 validation case).
R_EARTH_EGM96_M = 6378136.3
#: Unnormalised J2 of EGM96 (-sqrt(5) * C20bar), used by the J2 validation twin.
J2_EGM96 = 1.08262668355e-3
#: Unnormalised zonal harmonics J2..J6 of EGM96 (J_n = -sqrt(2n+1) * C_n0bar), used by the
#: Eckstein-Hechler mean-element theory. Source: EGM96 coefficients (NIMA TR8350.2).
J_ZONALS_EGM96 = {
    2: 1.08262668355e-3,
    3: -2.53265648533e-6,
    4: -1.61962159137e-6,
    5: -2.27296082869e-7,
    6: 5.40681239107e-7,
}
#: WGS84 ellipsoid (for geodetic coordinates of drag and ground stations).
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
#: Earth rotation rate (rad/s), IERS conventions (nominal; Earth orientation itself uses pyerfa).
OMEGA_EARTH_RAD_S = 7.292115146706979e-5
#: Standard gravity (m/s^2) for Isp -> exhaust velocity (CGPM 1901 / ISO 80000).
G0_M_S2 = 9.80665
#: Astronomical unit (m), IAU 2012 Resolution B2.
AU_M = 149597870700.0
#: Speed of light (m/s).
C_LIGHT_M_S = 299792458.0
#: Sun and Moon gravitational parameters (m^3/s^2), DE440 (TDB-compatible values).
MU_SUN_M3_S2 = 1.32712440041279419e20
MU_MOON_M3_S2 = 4.9028001184575496e12
#: Sun and Moon mean radii (m) for the conical shadow (IAU 2015 B3; Moon: IAU WG).
R_SUN_M = 695700000.0
R_MOON_M = 1737400.0
#: Seconds per day (time units in nanoseconds: ``interfaces.timeutil``).
DAY_S = 86400.0
