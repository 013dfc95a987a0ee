"""What the runs become: the command's tables, the figures, and the HTML report."""
