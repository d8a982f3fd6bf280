"""The types rosidl makes of an `.action` file, written here from
rosidl_parser's `Action` (not from the plant's code): the file's three parts
`<A>_Goal`, `<A>_Result`, `<A>_Feedback`; the services `<A>_SendGoal`
(request `goal_id`, `goal`; response `bool accepted`, `Time stamp`) and
`<A>_GetResult` (request `goal_id`; response `int8 status`, `result`); the
message `<A>_FeedbackMessage` (`goal_id`, `feedback`); every name under
`<pkg>/action/`, the goal id `unique_identifier_msgs/msg/UUID`.

`register(store)` adds them, and action_msgs/srv/CancelGoal's request and
response, to a rosbags type store (rosbags 0.11 has action_msgs' messages
but no services and no action types).
"""

from pathlib import Path

from rosbags.typesys import get_types_from_msg

IFACES = Path(__file__).resolve().parent.parent.parent / "ros2" / "interfaces"
ACTION = "simulation_interfaces/action/SimulateSteps"
UUID = "unique_identifier_msgs/msg/UUID"


def generated(a=ACTION):
    """The generated messages (.msg text with full type names) of action `a`,
    without the file's three parts."""
    return {
        f"{a}_SendGoal_Request": f"{UUID} goal_id\n{a}_Goal goal\n",
        f"{a}_SendGoal_Response": "bool accepted\nbuiltin_interfaces/msg/Time stamp\n",
        f"{a}_GetResult_Request": f"{UUID} goal_id\n",
        f"{a}_GetResult_Response": f"int8 status\n{a}_Result result\n",
        f"{a}_FeedbackMessage": f"{UUID} goal_id\n{a}_Feedback feedback\n",
    }


def parts(a=ACTION):
    """The file's three parts: {type name: .msg text}."""
    pkg, _, name = a.split("/")
    goal, result, feedback = (IFACES / pkg / "action" / f"{name}.action").read_text().split("---\n")
    return {f"{a}_Goal": goal, f"{a}_Result": result, f"{a}_Feedback": feedback}


def register(store, a=ACTION, cancel_goal=True):
    pkg, _, name = a.split("/")
    add = {}
    for t, text in parts(a).items():
        # parsed as a msg of the package (`Result` is simulation_interfaces/msg/Result), then named as rosidl names it
        ((_, v),) = get_types_from_msg(text, f"{pkg}/msg/{t.split('/')[-1]}").items()
        add[t] = v
    for t, text in generated(a).items():
        add.update(get_types_from_msg(text, t))
    if cancel_goal:
        req, resp = (IFACES / "action_msgs" / "srv" / "CancelGoal.srv").read_text().split("---\n")
        for part, text in (("Request", req), ("Response", resp)):
            ((_, v),) = get_types_from_msg(text, f"action_msgs/msg/CancelGoal_{part}").items()
            add[f"action_msgs/srv/CancelGoal_{part}"] = v
    store.register(add)
    return store
