"""What the results say: the cell rule, the regression gate against a baseline, two sweeps compared
case by case, and the intervals (Student's t, Wilson, bootstrap)."""
