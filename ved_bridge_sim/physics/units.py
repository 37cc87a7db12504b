"""Unit conversions used across the package."""

KMH_PER_M_PER_S = 3.6


def kmh_to_m_per_s(speed_kmh: float) -> float:
    """Convert km/h to m/s."""
    return speed_kmh / KMH_PER_M_PER_S


def m_per_s_to_kmh(speed_m_per_s: float) -> float:
    """Convert m/s to km/h."""
    return speed_m_per_s * KMH_PER_M_PER_S
