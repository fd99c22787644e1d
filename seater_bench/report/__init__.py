"""What a person reads: the paper's tables beside ours, plots, and one self-contained HTML page."""
