"""Small independent simulators of the paper's closed loop (plain numpy + scipy), used as stand-ins
for other people's implementations: one correct, and three with a planted mistake each."""
