"""truthsim: an independent reference ("truth") simulator of a front-based AWD SUV.

Not part of awd_sim and never imports it; it produces measurement-like logs for the workbench.
"""
