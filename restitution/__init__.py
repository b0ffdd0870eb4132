"""The application layer: tracks -> kinematics -> fits -> e_n -> statistics, and the CLI."""
