"""What rosapi's proxy.py calls of ros2cli's ros2topic.api (see ../README.md)."""

from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden


def get_topic_names_and_types(*, node, include_hidden_topics=False):
    return [(n, t) for n, t in node.get_topic_names_and_types()
            if include_hidden_topics or not topic_or_service_is_hidden(n)]


def get_topic_names(*, node, include_hidden_topics=False):
    return [n for n, _ in get_topic_names_and_types(node=node, include_hidden_topics=include_hidden_topics)]
