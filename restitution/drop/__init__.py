"""Per drop: pixels -> SI kinematics, the approach and rebound fits, their uncertainty, the drop's figures."""
