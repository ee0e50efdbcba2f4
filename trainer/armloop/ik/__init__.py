"""Inverse kinematics for the 7-DOF tsai7 arm (issue 4; docs/ik.md).

arms (the arm descriptions), kinematics (torch FK and Jacobian), vectors (the
shared FK vectors file), solve (the trainer's DLS), data (demonstrations and
uniform sets), seednet / seed_intref / seed_export / seed_pipeline (the
firmware's seed network); the study modules are docs/ik_study.md's."""
