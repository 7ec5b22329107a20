"""A node's DDS publishers and subscriptions moved to the Python CDR codecs of :mod:`cdr`.

A typed rclpy publication converts the Python message to its C struct and serializes it; a
typed reception deserializes and builds the Python message through its class's constructor
and properties. :func:`install` moves a node's publishers and subscriptions of the types
:func:`cdr.codec_for` handles to raw CDR (``publish(bytes)``, ``raw=True``) and encodes and
decodes with the codecs. The nodes' code does not change: their callbacks get the same
message objects, their ``publish`` takes them. ``DUALARM_CDR=rclpy`` turns :func:`install`
off (rclpy's conversions everywhere, for comparison: scripts/bench_infrastructure.py).
"""

from __future__ import annotations

from collections.abc import Callable
import os
import weakref

from dualarm_control.transport.cdr import Codec, codec_for

CDR_VARIABLE = 'DUALARM_CDR'
_TYPED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def enabled() -> bool:
    """Whether :func:`install` moves endpoints to these codecs (``$DUALARM_CDR`` not rclpy)."""
    value = os.environ.get(CDR_VARIABLE, '') or 'python'
    if value not in ('python', 'rclpy'):
        raise ValueError(f"{CDR_VARIABLE} must be 'python' or 'rclpy', got {value!r}")
    return value == 'python'


def install(node) -> list[str]:
    """Move ``node``'s publishers and subscriptions of covered types to CDR bytes.

    Call once the node made its endpoints, before it spins (a subscription is recreated:
    same topic, QoS and callback group). Its callbacks get the same messages, its
    publishers take the same messages (and bytes, as before). Returns the topics moved.
    """
    if not enabled():
        return []
    from rclpy.subscription import Subscription

    moved = []
    for subscription in list(node.subscriptions):
        codec = None if subscription.raw or subscription._callback_type != \
            Subscription.CallbackType.MessageOnly else codec_for(subscription.msg_type)
        if codec is None:
            continue
        callback = subscription.callback
        replacement = node.create_subscription(
            subscription.msg_type, subscription.topic_name,
            _decoding_callback(callback, codec, subscription.topic_name, node.get_logger()),
            subscription.qos_profile, callback_group=subscription.callback_group, raw=True)
        _TYPED[replacement] = callback
        node.destroy_subscription(subscription)
        moved.append(replacement.topic_name)
    for publisher in node.publishers:
        codec = codec_for(publisher.msg_type)
        if codec is None:
            continue
        publisher.publish = _encoding_publish(publisher.publish, codec)
        moved.append(publisher.topic_name)
    return sorted(set(moved))


def _decoding_callback(callback: Callable, codec: Codec, topic: str, logger) -> Callable:
    """Return the raw callback that decodes for ``callback``.

    Bytes that do not decode are dropped with an error (throttled), as a typed subscription
    drops them (silently), so that a writer of broken bytes cannot stop the node.
    """
    decode, name = codec.decode, codec.msg_type.__name__

    def decoding_callback(data: bytes) -> None:
        try:
            msg = decode(data)
        except Exception as error:      # noqa: BLE001 - any broken message is dropped
            logger.error(f'{topic}: dropped {len(data)} bytes that are no {name}: {error}',
                         throttle_duration_sec=1.0)
            return
        callback(msg)

    return decoding_callback


def _encoding_publish(publish: Callable, codec: Codec) -> Callable:
    encode, msg_type = codec.encode, codec.msg_type

    def encoding_publish(msg) -> None:
        publish(encode(msg) if type(msg) is msg_type else msg)

    return encoding_publish


def typed_callback(subscription) -> Callable | None:
    """Return the message callback of a subscription :func:`install` made raw, else None."""
    return _TYPED.get(subscription)
