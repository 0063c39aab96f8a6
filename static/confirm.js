// A form that destroys something asks first: <form data-confirm="Delete ...?">. Without scripts the
// form still works; the question is a guard against a slip of the thumb, not a permission.
document.addEventListener("submit", (event) => {
  const form = event.target;
  if (!(form instanceof HTMLFormElement) || !form.dataset.confirm) return;
  if (!window.confirm(form.dataset.confirm)) event.preventDefault();
});
