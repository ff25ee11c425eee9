# No domain randomization: every environment simulates the nominal robot.
{}
