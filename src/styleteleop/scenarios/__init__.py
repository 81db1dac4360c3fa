"""The paper's experiments (section 7.4) as reproducible scenarios: `styleteleop scenario NAME`.

A scenario runs one or more teleoperation runs, each into its own run folder (with its
report.html), checks them against the paper's results, and writes a scenario folder with
`scenario.json` and a self-contained `report.html` comparing target, measurement and paper.
"""
