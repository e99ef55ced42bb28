"""The paper's application: its Table 2 and 3 beside ours, the co-simulation against the reference,
Figures 5-9."""
