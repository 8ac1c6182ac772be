//! The planner: prompts, reply parsing, the goal-check template, the conversation.
